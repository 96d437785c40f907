"""scripts/error_budget.py: its variants isolate one cause each, its budget arithmetic, and
one short lock-step run whose error signal is the report's."""

from __future__ import annotations

import numpy as np
import pytest

from shared.config import config_to_toml, load_config, nominal_plant
from tests.scripts.conftest import script_module


@pytest.fixture(scope="module")
def eb(repo_root):
    with script_module(repo_root / "scripts" / "error_budget.py") as module:
        yield module


def _plant_toml(config) -> str:
    text = config_to_toml(config)
    return text[text.index("[plant]"):]


def test_every_departure_off_is_the_nominal_plant(eb):
    items = [i for items, departs in eb.CAUSES.values() if departs for i in items]
    assert _plant_toml(load_config(None, items)) == _plant_toml(nominal_plant(load_config()))


def test_a_cause_alone_keeps_only_that_departure(eb):
    by_name = {v.name: v for v in eb.variants()}
    alone = eb.config_of(by_name["nominal +payload offset"], [])
    assert list(alone.plant.departures.payload_offset_m) == [0.01, 0.0]
    assert alone.plant.departures.payload_extra_fraction == 0.0
    assert alone.plant.departures.damping_factor == 1.0
    assert not np.any(alone.plant.coulomb_friction_n)
    off = eb.config_of(by_name["default -friction"], [])
    assert not np.any(off.plant.coulomb_friction_n)
    assert off.plant.departures.payload_extra_fraction == 0.1
    nominal_fast = eb.config_of(by_name["nominal -estimator 80->200 Hz"], [])
    assert nominal_fast.control.estimator_bandwidth_hz == 200.0
    assert not np.any(nominal_fast.plant.coulomb_friction_n)


def _result(name, err, ticks=None):
    ticks = np.arange(len(err)) if ticks is None else ticks
    return {"variant": name, "_err": err, "_ticks": ticks}


def test_a_linear_error_splits_into_its_causes(eb):
    rng = np.random.default_rng(3)
    nominal = rng.normal(size=(500, 6)) * 1e-6
    parts = {c: rng.normal(size=(500, 6)) * 1e-5 * (k + 1) for k, c in enumerate(eb.CAUSES)
             if eb.CAUSES[c][1]}
    default = nominal + sum(parts.values())
    results = {"default": _result("default", default), "nominal": _result("nominal", nominal)}
    for cause, part in parts.items():
        results[f"default -{cause}"] = _result(f"default -{cause}", default - part)
        results[f"nominal +{cause}"] = _result(f"nominal +{cause}", nominal + part)
    rows = {r["cause"]: r for r in eb.budget(results)}
    projections = sum(rows[c]["in_default"]["projection_pos"] for c in parts)
    own = float(np.sum(default[:, :3] * nominal[:, :3]) / np.sum(default[:, :3] ** 2))
    assert projections + own == pytest.approx(1.0, abs=1e-12)
    friction = parts["friction"][:, :3]
    expected = np.sqrt(np.mean(np.sum(friction ** 2, axis=1)))
    assert rows["friction"]["in_default"]["rms_pos"] == pytest.approx(expected * 1e6)
    assert rows["friction"]["alone"]["rms_pos"] == pytest.approx(expected * 1e6)
    assert rows["delay 2->1"] == {"cause": "delay 2->1"}
    assert eb.linearity(results) == pytest.approx((0.0, 0.0), abs=1e-12)


def test_a_cause_removed_from_the_nominal_counts_with_its_sign(eb):
    nominal = np.tile([1e-6, 0, 0, 1e-6, 0, 0], (10, 1))
    faster = nominal * 0.25
    results = {"default": _result("default", nominal * 4), "nominal": _result("nominal", nominal),
               "nominal -delay 2->1": _result("nominal -delay 2->1", faster)}
    row = {r["cause"]: r for r in eb.budget(results)}["delay 2->1"]["alone"]
    assert row["rms_pos"] == pytest.approx(0.75)
    assert row["share_pos"] == pytest.approx(0.75 / 4)
    assert row["projection_pos"] == pytest.approx(0.75)


def test_contributions_use_the_common_ticks_only(eb):
    a = _result("a", np.ones((5, 6)), np.arange(10, 15))
    b = _result("b", np.zeros((4, 6)), np.arange(12, 16))
    c, e = eb.contribution(a, b)
    assert c.shape == e.shape == (3, 6)


def test_one_short_run_gives_the_reports_figures(eb):
    variant = eb.Variant("nominal", "nominal", ())
    r = eb.run_variant(variant, "paper-smooth", [], duration_s=1.6)
    assert r["exit_code"] == 0
    assert len(r["_err"]) == len(r["_ticks"]) > 500
    rms = np.sqrt(np.mean(r["_err"] ** 2, axis=0))
    np.testing.assert_allclose(rms, r["rms"], rtol=1e-9)
    assert r["inside_after_transient_min"] == 1.0
    assert 0 < r["force_peak_n"] < 720
