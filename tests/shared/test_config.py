"""The machine description: layering, validation messages, round trips."""

from __future__ import annotations

import dataclasses
import textwrap

import numpy as np
import pytest

from shared.config import Config, config_to_toml, describe, load_config
from shared.config._schema import to_plain
from shared.errors import ConfigError


def write(tmp_path, text: str):
    path = tmp_path / "machine.toml"
    path.write_text(textwrap.dedent(text))
    return path


def problems(path=None, overrides=()):
    with pytest.raises(ConfigError) as info:
        load_config(path, overrides)
    return info.value.problems


def keys(path=None, overrides=()):
    return [p.key for p in problems(path, overrides)]


def plain(config: Config) -> dict:
    return {"nominal": to_plain(config), "plant": to_plain(config.plant.machine)}


def test_default_file_is_the_built_in_machine(config, repo_root):
    assert plain(load_config(repo_root / "configs" / "default.toml")) == plain(config)


def test_shown_configuration_loads_back_to_itself(tmp_path):
    custom = load_config(overrides=["platform.mass_kg=91.5", "plant.platform.mass_kg=99.0",
                                    "plant.coulomb_friction_n=[1, 2, 3, 4, 5, 6]"])
    again = load_config(write(tmp_path, config_to_toml(custom)))
    assert plain(again) == plain(custom)


@pytest.mark.parametrize("overrides", [
    ["plant.platform.mass_kg=89.0", "plant.actuator.damping_ns_per_m=80.0"],  # plant = nominal
    ["platform.mass_kg=80.0"],  # another nominal machine, no plant overrides
    ["platform.mass_kg=80.0", "plant.platform.mass_kg=85.0"],
    ["plant.departures.damping_factor=1.0", "plant.actuator.damping_ns_per_m=80.0"],
])
def test_shown_configuration_round_trips_plant_values_equal_to_nominal(tmp_path, overrides):
    custom = load_config(overrides=overrides)
    again = load_config(write(tmp_path, config_to_toml(custom)))
    assert plain(again) == plain(custom)


def test_default_machine_matches_the_issue(config):
    g = config.geometry
    assert np.allclose(np.linalg.norm(g.base_joints_m[:, :2], axis=1), 0.40)
    assert np.allclose(np.linalg.norm(g.platform_joints_m[:, :2], axis=1), 0.25)
    base_deg = np.degrees(np.arctan2(g.base_joints_m[:, 1], g.base_joints_m[:, 0])) % 360
    plat_deg = np.degrees(np.arctan2(g.platform_joints_m[:, 1], g.platform_joints_m[:, 0])) % 360
    assert np.allclose(base_deg, [350, 10, 110, 130, 230, 250])
    assert np.allclose(plat_deg, [310, 50, 70, 170, 190, 290])
    assert config.platform.mass_kg == 89.0
    # COM of plate (15 kg at -0.015 m) and payload (74 kg at +0.15 m).
    assert config.platform.com_m[2] == pytest.approx((15 * -0.015 + 74 * 0.15) / 89, abs=1e-4)
    assert config.actuator.metres_per_count == pytest.approx(0.025 / 12000)


def test_partial_file_keeps_the_rest_from_the_defaults(tmp_path, config):
    loaded = load_config(write(tmp_path, """
        [platform]
        mass_kg = 95.0
        [leg.rod]
        mass_kg = 2.0
    """))
    assert loaded.platform.mass_kg == 95.0
    assert loaded.leg.rod.mass_kg == 2.0
    assert loaded.leg.rod.com_from_platform_joint_m == config.leg.rod.com_from_platform_joint_m
    assert np.array_equal(loaded.platform.inertia_kgm2, config.platform.inertia_kgm2)
    assert to_plain(loaded.actuator) == to_plain(config.actuator)


def test_set_overrides_come_after_the_file(tmp_path):
    path = write(tmp_path, "[platform]\nmass_kg = 95.0\n")
    assert load_config(path, ["platform.mass_kg=97.5"]).platform.mass_kg == 97.5
    assert load_config(None, ["hal.board=sim"]).hal.board == "sim"
    assert load_config(None, ["actuator.force_rated_n=300"]).actuator.force_rated_n == 300.0


def test_plant_overrides_change_only_the_true_machine():
    c = load_config(overrides=["plant.platform.mass_kg=96.4",
                               "plant.actuator.damping_ns_per_m=120"])
    assert c.platform.mass_kg == 89.0 and c.plant.machine.platform.mass_kg == 96.4
    assert c.plant.machine.actuator.damping_ns_per_m == 120.0
    # A nominal change with no plant override carries into the plant.
    c2 = load_config(overrides=["leg.rod.mass_kg=2.5"])
    assert c2.plant.machine.leg.rod.mass_kg == 2.5


def test_objects_are_frozen(config):
    with pytest.raises(dataclasses.FrozenInstanceError):
        config.platform.mass_kg = 1.0
    with pytest.raises(ValueError):
        config.geometry.base_joints_m[0, 0] = 1.0


def test_unknown_keys_are_named_with_their_full_path(tmp_path):
    found = problems(write(tmp_path, """
        [leg.rod]
        mas_kg = 1.0
        [gemetry]
        x = 1
    """))
    by_key = {p.key: p for p in found}
    assert set(by_key) == {"leg.rod.mas_kg", "gemetry"}
    assert "mass_kg" in by_key["leg.rod.mas_kg"].expected
    assert "geometry" in by_key["gemetry"].expected
    assert keys(None, ["plant.platform.mas=1"]) == ["plant.platform.mas"]


@pytest.mark.parametrize("override, key, found, expected", [
    ("platform.mass_kg=-1", "platform.mass_kg", "-1", "> 0"),
    ("platform.mass_kg='heavy'", "platform.mass_kg", "'heavy'", "a number"),
    ("actuator.encoder_counts_per_rev=12000.5", "actuator.encoder_counts_per_rev", "12000.5",
     "an integer"),
    ("actuator.encoder_counts_per_rev=true", "actuator.encoder_counts_per_rev", "True",
     "an integer"),
    ("platform.com_m=[0, 0]", "platform.com_m", "shape 2", "shape 3"),
    ("platform.com_m=[0, 0, nan]", "platform.com_m", "nan", "finite"),
    ("platform.inertia_kgm2=[[1, 0.5, 0], [0, 1, 0], [0, 0, 1]]", "platform.inertia_kgm2",
     "0.5", "symmetric"),
    ("platform.inertia_kgm2=[[1, 0, 0], [0, -1, 0], [0, 0, 1]]", "platform.inertia_kgm2",
     "eigenvalues", "positive definite"),
    ("platform.inertia_kgm2=[[1, 0, 0], [0, 1, 0], [0, 0, 3]]", "platform.inertia_kgm2",
     "principal moments", "I1 + I2 >= I3"),
    ("geometry.leg_length_min_m=0.8", "geometry.leg_length_min_m, geometry.leg_length_max_m",
     "0.8 m and 0.71 m", "leg_length_min_m < leg_length_max_m"),
    ("geometry.neutral_height_m=0.9", "geometry.neutral_height_m", "leg 1 0.937705 m",
     "strictly between"),
    ("geometry.platform_joints_m=[[0.16, -0.19, 0], [0.16, -0.19, 0], [0.08, 0.23, 0], "
     "[-0.24, 0.04, 0], [-0.24, -0.04, 0], [0.08, -0.23, 0]]", "geometry.platform_joints_m",
     "joints 1 and 2", "six distinct joints"),
    ("actuator.force_peak_n=100", "actuator.force_peak_n", "100 N", "force_rated_n = 240"),
    ("kinematics.fk_max_iterations=0", "kinematics.fk_max_iterations", "0", ">= 1"),
    ("hal.board=5", "hal.board", "5", "a string"),
    ("geometry=3", "geometry", "3", "a table"),
    ("plant.machine=1", "plant.machine", "an unknown key", "platform"),
    ("kinematics.fk_condition_limit=20", "kinematics.fk_condition_limit", "20",
     "neutral pose's condition 26.6"),
    ('platform.com_m=["0", "0", "0.1"]', "platform.com_m", "'0'", "an array of numbers"),
    ("platform.com_m=[true, false, true]", "platform.com_m", "True", "an array of numbers"),
    ("kinematics.fk_max_iterations=" + "9" * 400, "kinematics.fk_max_iterations",
     "(overflows a 64-bit integer)", "<= 100"),
    ("leg.cylinder.inertia_axial_kgm2=1.0", "leg.cylinder", "axial 1 kg m^2",
     "2 x transverse >= axial"),
    ("geometry.leg_length_max_m=0.5", "geometry.leg_length_min_m, geometry.leg_length_max_m",
     "0.51 m and 0.5 m", "leg_length_min_m < leg_length_max_m"),
    ("geometry.platform_joints_m=[[0.3939231012048832, -0.06945927106677213, 0], "
     "[0.16, 0.19, 0], [0.08, 0.23, 0], [-0.24, 0.04, 0], [-0.24, -0.04, 0], [0.08, -0.23, 0]]",
     "geometry", "leg 1 vertical at neutral", "no vertical leg"),
])
def test_each_bad_value_gets_its_message(override, key, found, expected):
    (problem,) = problems(None, [override])
    assert problem.key == key
    assert found in problem.found
    assert expected in problem.expected


def test_every_problem_is_reported_at_once(tmp_path):
    found = keys(write(tmp_path, """
        [platform]
        mass_kg = 0
        [actuator]
        lead_m = -0.025
        [leg.cylinder]
        bogus = 1
    """))
    assert sorted(found) == ["actuator.lead_m", "leg.cylinder.bogus", "platform.mass_kg"]


def test_file_encoding(tmp_path):
    bom = tmp_path / "bom.toml"
    bom.write_bytes(b"\xef\xbb\xbf[platform]\nmass_kg = 90.0\n")
    assert load_config(bom).platform.mass_kg == 90.0
    latin = tmp_path / "latin.toml"
    latin.write_bytes(b"# caf\xe9\n[platform]\nmass_kg = 90.0\n")
    (problem,) = problems(latin)
    assert "not UTF-8" in problem.found


def test_file_problems(tmp_path):
    (missing,) = problems(tmp_path / "nope.toml")
    assert missing.found == "no such file"
    (syntax,) = problems(write(tmp_path, "[platform\nmass_kg = 1"))
    assert "invalid TOML" in syntax.found
    (form,) = problems(None, ["platform.mass_kg"])
    assert "section.key=value" in form.expected


def test_message_lists_key_found_expected(tmp_path):
    with pytest.raises(ConfigError) as info:
        load_config(write(tmp_path, "[platform]\nmass_kg = -3\n"))
    text = str(info.value)
    assert "machine.toml: 1 problem(s)" in text
    assert "platform.mass_kg: found -3, expected a number > 0 and <= 1e+06 [kg]" in text


# The keys without a physical unit, each with what it is instead and why. Every other key
# must name its unit; a key that gains one, or goes away, leaves this table too.
UNITLESS = {
    "kinematics.fk_max_iterations": "count: Newton steps",
    "kinematics.fk_condition_limit": "dimensionless: a ratio of matrix norms",
    "hal.board": "enum: a backend's name",
    "host.rt_priority": "index: a SCHED_FIFO priority level, 1..99 (0: the ordinary scheduling)",
    "dpram.instance": "text: the instance's name, part of the segment's name",
    "dpram.checksum": "enum: auto | on | off",
    "hal.address": "text: a device path or host:port, the backend's to read",
    "hal.sim.integrator": "enum: a MuJoCo integrator's name",
    "hal.sim.closure_impedance": "dimensionless: MuJoCo's solimp d0, a fraction in (0, 1)",
    "hal.sim.seed": "count: an integer that names a random stream",
    "plant.departures.payload_share": "dimensionless: a fraction of the platform's mass",
    "plant.departures.payload_extra_fraction": "dimensionless: a fraction of the payload",
    "plant.departures.damping_factor": "dimensionless: a ratio of true to nominal",
    "plant.departures.reflected_inertia_factor": "dimensionless: a ratio of true to nominal",
    "plant.faults.encoder_jump.enabled": "flag",
    "plant.faults.encoder_jump.leg": "index: leg 1..6",
    "plant.faults.encoder_freeze.enabled": "flag",
    "plant.faults.encoder_freeze.leg": "index: leg 1..6",
    "plant.faults.dac_stuck.enabled": "flag",
    "plant.faults.dac_stuck.channel": "index: DAC channel 0..7",
    "plant.faults.amplifier.enabled": "flag",
    "plant.faults.amplifier.leg": "index: leg 1..6",
    "host.approach_margin": "dimensionless: a share of the actuator's limits",
    "telemetry.enabled": "flag",
    "hal.pause_on_steal": "flag",
    "telemetry.port": "index: a tcp port number",
    "telemetry.role": "enum: listen | connect",
}
_KINDS = ("dimensionless", "enum", "count", "index", "flag", "text")


def test_every_parameter_documents_its_unit_or_is_dimensionless():
    rows = describe(Config)
    assert len(rows) > 25
    unitless = {key for key, spec in rows if not spec.unit}
    assert sorted(unitless - set(UNITLESS)) == [], "keys with no unit and no reason here"
    assert sorted(set(UNITLESS) - unitless) == [], "stale entries: unit given or key gone"
    for key, why in UNITLESS.items():
        assert why.split(":")[0] in _KINDS, (key, why)
