"""The simulated plant's departures from the nominal machine: relative to whatever machine is
loaded, overridden by [plant.<section>], listed by plant_departures, switched off by
nominal_plant; and the plant's power-up pose derived from the homing reference pose."""

from __future__ import annotations

import textwrap

import numpy as np
import pytest

from shared.config import config_to_toml, load_config, nominal_plant, plant_departures
from shared.config._bodies import payload_platform
from shared.config._schema import to_plain

SHARE = 74.0 / 89.0          # the default payload's share of the default platform


def plain(config) -> dict:
    return {"nominal": to_plain(config), "plant": to_plain(config.plant.machine)}


def round_trip(tmp_path, config):
    path = tmp_path / "shown.toml"
    path.write_text(config_to_toml(config))
    return load_config(path)


def test_the_default_plant_is_what_it_was():
    """Payload 74 -> 81.4 kg, 10 mm off-centre, as the default plate and payload's parts
    give it, to the digit; damping 100 and reflected inertia 2.0 exactly."""
    true = load_config().plant.machine
    was = payload_platform(81.4, (0.010, 0.0))
    assert true.platform.mass_kg == was["mass_kg"] == 96.4
    assert true.platform.com_m.tolist() == was["com_m"] == [0.008444, 0.0, 0.124326]
    assert true.platform.inertia_kgm2.tolist() == was["inertia_kgm2"]
    assert (true.actuator.damping_ns_per_m, true.actuator.reflected_inertia_kg) == (100.0, 2.0)


def test_departures_follow_a_changed_actuator():
    """The issue's case: --set actuator.force_peak_n silently removed the damping mismatch."""
    config = load_config(None, ["actuator.force_peak_n=700", "actuator.damping_ns_per_m=60"])
    assert config.plant.machine.actuator.damping_ns_per_m == 75.0            # x 1.25
    assert config.plant.machine.actuator.reflected_inertia_kg == 2.0
    assert config.plant.machine.actuator.force_peak_n == 700.0


def test_departures_follow_a_copy_of_the_default_file_with_another_platform(tmp_path,
                                                                           repo_root):
    """The issue's case: a copy of default.toml with a 50 kg platform gave a 96.4 kg plant."""
    text = (repo_root / "configs" / "default.toml").read_text()
    assert text.count("mass_kg = 89.0") == 1
    path = tmp_path / "light.toml"
    path.write_text(text.replace("mass_kg = 89.0", "mass_kg = 50.0"))
    config = load_config(path)
    payload = SHARE * 50.0
    assert config.platform.mass_kg == 50.0
    assert config.plant.machine.platform.mass_kg == pytest.approx(50.0 + 0.1 * payload,
                                                                  abs=1e-6)
    # the 10 % heavier payload moved 10 mm in x: the COM moves by 1.1 payload x 10 mm / mass
    shift = config.plant.machine.platform.com_m - config.platform.com_m
    assert shift[0] == pytest.approx(1.1 * payload * 0.010 / (50.0 + 0.1 * payload), abs=1e-6)


def test_explicit_plant_keys_win_over_the_departures():
    config = load_config(None, ["plant.platform.mass_kg=99.0",
                                "plant.actuator.damping_ns_per_m=120"])
    true = config.plant.machine
    assert true.platform.mass_kg == 99.0 and true.actuator.damping_ns_per_m == 120.0
    assert true.platform.com_m.tolist() == [0.008444, 0.0, 0.124326]   # still departed
    assert true.actuator.reflected_inertia_kg == 2.0


def test_no_departures_leave_the_nominal_machine_bit_for_bit():
    odd = ["platform.com_m=[0.0001234567891, 0, 0.12]", "actuator.damping_ns_per_m=81.23456789"]
    none = ["plant.departures.payload_extra_fraction=0", "plant.departures.payload_offset_m=[0, 0]",
            "plant.departures.damping_factor=1", "plant.departures.reflected_inertia_factor=1"]
    config = load_config(None, odd + none)
    for name in ("geometry", "platform", "leg", "actuator", "world"):
        assert to_plain(getattr(config.plant.machine, name)) == to_plain(getattr(config, name))


def test_plant_departures_lists_every_difference():
    rows = {what: (nominal, true) for what, nominal, true in plant_departures(load_config())}
    assert rows["platform.mass_kg"] == (89.0, 96.4)
    assert rows["actuator.damping_ns_per_m"] == (80.0, 100.0)
    assert rows["actuator.reflected_inertia_kg"] == (1.9, 2.0)
    assert rows["plant.coulomb_friction_n"] == ([0.0] * 6, [10.0] * 6)
    assert set(rows) == {"platform.mass_kg", "platform.com_m", "platform.inertia_kgm2",
                         "actuator.damping_ns_per_m", "actuator.reflected_inertia_kg",
                         "plant.coulomb_friction_n"}
    more = load_config(None, ["plant.amplifier.force_per_volt_n_per_v=75",
                              "plant.amplifier.lag_s=0.002", "plant.disturbance.duration_s=1",
                              "plant.geometry.neutral_height_m=0.56"])
    rows = {what: (nominal, true) for what, nominal, true in plant_departures(more)}
    assert rows["plant.amplifier.force_per_volt_n_per_v"] == (72.0, 75.0)
    assert rows["plant.amplifier.lag_s"] == (0.0, 0.002)
    assert rows["geometry.neutral_height_m"] == (0.55, 0.56)
    assert rows["plant.disturbance"][0] == "off" and "for 1 s" in rows["plant.disturbance"][1]


def test_nominal_plant_turns_every_departure_off(tmp_path):
    config = load_config(None, ["plant.amplifier.lag_s=0.002", "plant.disturbance.duration_s=1",
                                "plant.geometry.neutral_height_m=0.56",
                                "plant.faults.amplifier.enabled=true"])
    assert len(plant_departures(config)) == 9
    nominal = nominal_plant(config)
    assert plant_departures(nominal) == []
    assert plain(nominal)["plant"] == {name: to_plain(getattr(config, name))
                                       for name in plain(nominal)["plant"]}
    assert not nominal.plant.coulomb_friction_n.any()
    assert nominal.plant.faults.amplifier.enabled                 # the board's, kept
    assert plain(round_trip(tmp_path, nominal)) == plain(nominal)
    assert plant_departures(round_trip(tmp_path, nominal)) == []


@pytest.mark.parametrize("overrides", [
    [],
    ["plant.departures.payload_extra_fraction=-0.25", "plant.departures.damping_factor=0.9"],
    ["platform.mass_kg=60", "plant.departures.payload_offset_m=[0, -0.02]",
     "plant.platform.com_m=[0.0, 0.0, 0.13]"],
])
def test_shown_departures_load_back_to_the_same_plant(tmp_path, overrides):
    config = load_config(None, overrides)
    assert plain(round_trip(tmp_path, config)) == plain(config)


def test_removing_the_whole_payload_leaves_the_plate():
    config = load_config(None, ["plant.departures.payload_extra_fraction=-1",
                                "plant.departures.payload_offset_m=[0, 0]"])
    plate = config.plant.machine.platform          # 15 kg disc r 0.25 m, 0.03 m, below O_u
    assert plate.mass_kg == 15.0 and plate.com_m.tolist() == [0.0, 0.0, -0.015]
    assert np.diag(plate.inertia_kgm2) == pytest.approx(
        [15 * (3 * 0.25 ** 2 + 0.03 ** 2) / 12] * 2 + [15 * 0.25 ** 2 / 2], abs=1e-6)


# ---- the plant's power-up pose -------------------------------------------------------------

def test_the_plant_powers_up_where_homing_says():
    """The issue's case: a 10 mm difference between reference_pose and the sim's initial
    pose was accepted. The power-up pose is the reference pose unless an offset says not."""
    config = load_config(None, ["hal.homing.reference_pose=[0.01, 0, 0, 0, 0.02, 0]"])
    assert config.hal.sim_power_up_pose.tolist() == [0.01, 0, 0, 0, 0.02, 0]
    offset = load_config(None, ["hal.homing.reference_pose=[0.01, 0, 0, 0, 0.02, 0]",
                                "hal.sim.power_up_offset=[0, 0, 0.005, 0, 0, 0]"])
    assert np.array_equal(offset.hal.sim_power_up_pose, [0.01, 0, 0.005, 0, 0.02, 0])


def test_the_old_initial_pose_key_is_an_unknown_key(tmp_path):
    path = tmp_path / "old.toml"
    path.write_text(textwrap.dedent("""
        [hal.sim]
        initial_pose = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    """))
    with pytest.raises(ValueError, match="hal.sim.initial_pose: found an unknown key, "
                                         "expected one of: .*power_up_offset"):
        load_config(path)
