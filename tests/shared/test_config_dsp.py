"""The [dsp] section: the servo period, and the watchdog timeout checked against it."""

from __future__ import annotations

import pytest

from shared.config import WATCHDOG_MIN_PERIODS, Config, describe, load_config
from shared.errors import ConfigError


def problems(*overrides):
    with pytest.raises(ConfigError) as info:
        load_config(None, list(overrides))
    return info.value.problems


def test_the_period_is_an_integer_in_nanoseconds():
    assert load_config().dsp.period_ns == 1_000_000
    assert load_config(None, ["dsp.period_ns=500000"]).dsp.period_ns == 500_000
    spec = dict(describe(Config))["dsp.period_ns"]
    assert spec.unit == "ns" and spec.ge == 100_000 and spec.le == 100_000_000


@pytest.mark.parametrize("value, expected", [
    ("99999", ">= 100000"), ("100000001", "<= 1e+08"), ("1e6", "an integer"),
    ("true", "an integer"),
])
def test_a_bad_period_is_refused(value, expected):
    (problem,) = problems(f"dsp.period_ns={value}", "hal.watchdog.timeout_s=0.5")
    assert problem.key == "dsp.period_ns" and expected in problem.expected


def test_the_watchdog_must_outlast_two_periods():
    assert WATCHDOG_MIN_PERIODS == 2
    assert load_config(None, ["hal.watchdog.timeout_s=0.002"]).hal.watchdog.timeout_s == 0.002
    (problem,) = problems("hal.watchdog.timeout_s=0.001999")
    assert problem.key == "hal.watchdog.timeout_s" and problem.found == "0.001999"
    assert "2 servo periods of dsp.period_ns = 1000000 ns" in problem.expected
    assert ">= 0.002 s" in problem.expected
    (problem,) = problems("dsp.period_ns=4000000",        # 5 ms is 1.25 periods of 4 ms
                          "hal.watchdog.timeout_s=0.005")
    assert problem.key == "hal.watchdog.timeout_s" and ">= 0.008 s" in problem.expected
    assert load_config(None, ["dsp.period_ns=500000", "hal.watchdog.timeout_s=0.001"]
                       ).hal.watchdog.timeout_s == 0.001


def test_the_default_timeout_is_the_documented_fifty_periods(config):
    assert round(config.hal.watchdog.timeout_s * 1e9) == 50 * config.dsp.period_ns


def test_it_is_reported_with_the_other_cross_section_problems():
    found = [p.key for p in problems("hal.watchdog.timeout_s=0.001",
                                     "hal.homing.reference_pose=[0, 0, 1, 0, 0, 0]")]
    assert sorted(found) == ["hal.homing.reference_pose", "hal.watchdog.timeout_s"]


def test_the_cli_exits_2_on_a_short_timeout(capsys):
    from pc_host.cli import main
    assert main(["config", "show", "--set", "hal.watchdog.timeout_s=0.001"]) == 2
    assert "hal.watchdog.timeout_s: found 0.001" in capsys.readouterr().err
