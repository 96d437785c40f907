"""Rules that keep a configuration from breaking the board, each at its edge: the DAC's full
scale against the peak force, encoder aliasing, the timer, the board's name, integers that
overflow their field, magnitudes beyond a physical range."""

from __future__ import annotations

import sys
from importlib.metadata import EntryPoint

import numpy as np
import pytest

import shared.config._boards as boards_table
from shared.config import COUNTS_PER_PERIOD_MAX, ENTRY_POINT_GROUP, load_config
from shared.errors import ConfigError

# 0.1 s servo periods: a watchdog longer than a period, and gains the discrete loop holds at
# that period (lambda T and k / s_o T well inside the stable range: shared.config's gain rule)
SLOW_SERVO = ["dsp.period_ns=100000000", "hal.watchdog.timeout_s=0.5",
              "control.lambda_rad_s=1", "control.k_n_per_kg=0.05"]

DAC_KEYS = "hal.scaling.force_per_volt_n_per_v, actuator.force_peak_n"
ENCODER_KEYS = ("actuator.speed_max_mps, hal.encoder.max_speed_mps, dsp.period_ns, "
                "actuator.lead_m, actuator.encoder_counts_per_rev")


def problems(*overrides: str):
    with pytest.raises(ConfigError) as info:
        load_config(None, list(overrides))
    return info.value.problems


def above(x: float) -> float:
    return float(np.nextafter(x, np.inf))


# ---- the DAC's full scale: force_per_volt x 10 V >= force_peak_n ---------------------------

def test_the_dac_full_scale_may_equal_the_peak_force():
    config = load_config(None, ["actuator.force_peak_n=720.0"])        # 72 N/V x 10 V
    assert config.hal.scaling.force_per_volt_n_per_v * 10 == config.actuator.force_peak_n


@pytest.mark.parametrize("override", [f"actuator.force_peak_n={above(720.0)!r}",
                                      f"hal.scaling.force_per_volt_n_per_v={72 - 1e-12!r}"])
def test_a_peak_force_beyond_the_dac_full_scale_is_refused(override):
    (problem,) = problems(override)
    assert problem.key == DAC_KEYS
    assert "at the DAC's full scale, below the peak force 720" in problem.found
    assert "force_per_volt_n_per_v >= 720 N / 10 V = 72 N/V" in problem.expected


def test_the_plant_amplifier_must_reach_the_true_peak():
    (problem,) = problems("plant.amplifier.force_per_volt_n_per_v=71.9")
    assert problem.key == "plant.amplifier.force_per_volt_n_per_v, actuator.force_peak_n"
    assert "719 N at the DAC's full scale" in problem.found
    (true_peak,) = problems("plant.actuator.force_peak_n=720.5")
    assert true_peak.key == ("plant.amplifier.force_per_volt_n_per_v, "
                             "plant.actuator.force_peak_n")
    weaker = load_config(None, ["plant.amplifier.force_per_volt_n_per_v=71.9",
                                "plant.actuator.force_peak_n=719"])
    assert weaker.plant.machine.actuator.force_peak_n == 719.0


# ---- encoder aliasing: counts per period at the highest speed -------------------------------

# 1.5 m/s (hal.encoder.max_speed_mps, above actuator.speed_max_mps 1.25) x 1 ms x 12000
# counts/rev / lead = 18 / lead counts per period: at the bound for this lead.
EDGE_LEAD_M = 18.0 / COUNTS_PER_PERIOD_MAX


def test_counts_per_period_at_the_bound_are_accepted():
    assert COUNTS_PER_PERIOD_MAX == 2 ** 20                       # 2^23 / 8
    lead = EDGE_LEAD_M * (1 + 1e-9)
    assert load_config(None, [f"actuator.lead_m={lead!r}"]).actuator.lead_m == lead


@pytest.mark.parametrize("prefix", ["", "plant."])
def test_counts_per_period_beyond_the_bound_are_refused(prefix):
    (problem,) = problems(f"{prefix}actuator.lead_m={EDGE_LEAD_M * (1 - 1e-9)!r}")
    assert problem.key == ENCODER_KEYS.replace("actuator.", f"{prefix}actuator.")
    assert "1.04858e+06 counts per servo period at 1.5 m/s" in problem.found
    assert "at most 1048576 counts per period" in problem.expected
    assert "24-bit counter's range / 8" in problem.expected


def test_the_faster_of_the_two_speeds_counts():
    lead = f"actuator.lead_m={EDGE_LEAD_M * (1 + 1e-9)!r}"
    (problem,) = problems(lead, "hal.encoder.max_speed_mps=1.6")
    assert problem.key == ENCODER_KEYS and "at 1.6 m/s" in problem.found
    (problem,) = problems(lead, "actuator.speed_max_mps=1.6")
    assert problem.key == ENCODER_KEYS and "at 1.6 m/s" in problem.found


def test_a_longer_period_counts_more():
    slow = SLOW_SERVO
    (problem,) = problems(*slow, "actuator.encoder_counts_per_rev=200000")
    assert problem.key == ENCODER_KEYS and "1.2e+06 counts" in problem.found
    assert load_config(None, [*slow, "actuator.encoder_counts_per_rev=170000"]
                       ).dsp.period_ns == 100_000_000


# ---- the simulated board's 18-bit timer ----------------------------------------------------

@pytest.mark.parametrize("hz", [1000, 131_071_000])      # 1 and 2^17 - 1 ticks per 1 ms
def test_timer_rates_within_the_range_are_accepted(hz):
    assert load_config(None, [f"hal.sim.timer_hz={hz}"]).hal.sim.timer_hz == hz


@pytest.mark.parametrize("hz, ticks", [(999, "0.999 ticks"), (131_072_000, "131072 ticks")])
def test_timer_rates_outside_the_range_are_refused(hz, ticks):
    (problem,) = problems(f"hal.sim.timer_hz={hz}")
    assert problem.key == "hal.sim.timer_hz, dsp.period_ns"
    assert ticks in problem.found and "18-bit timer" in problem.found
    assert "timer_hz from 1000 to below 1.31072e+08 Hz" in problem.expected
    # Only the simulated board has this timer.
    assert load_config(None, [f"hal.sim.timer_hz={hz}", "hal.board=loopback"])


# ---- hal.board -----------------------------------------------------------------------------

@pytest.mark.parametrize("name, found", [
    ("nosuch", "'nosuch'"),
    ("spm_no_such_vendor.port:Port", "whose package 'spm_no_such_vendor' is not installed"),
    ("hal.sim:", "'hal.sim:'"),
    ("a b:C", "'a b:C'"),
])
def test_an_unknown_board_is_refused_naming_the_known_ones(name, found):
    (problem,) = problems(f"hal.board={name!r}")
    assert problem.key == "hal.board" and found in problem.found
    assert "(sim, loopback;" in problem.expected and ENTRY_POINT_GROUP in problem.expected


def test_a_module_class_board_is_found_without_importing_it():
    assert "pydoc_data" not in sys.modules
    config = load_config(None, ["hal.board='pydoc_data.topics:Nothing'"])
    assert config.hal.board == "pydoc_data.topics:Nothing"
    assert "pydoc_data" not in sys.modules          # found by find_spec, not imported


def test_an_installed_plugin_is_a_known_board(monkeypatch):
    eps = [EntryPoint("vendorx", "spm_vendorx.port:Port", ENTRY_POINT_GROUP)]
    monkeypatch.setattr(boards_table, "entry_points",
                        lambda group: eps if group == ENTRY_POINT_GROUP else [])
    assert load_config(None, ["hal.board=vendorx"]).hal.board == "vendorx"
    (problem,) = problems("hal.board=vendory")
    assert "(sim, loopback, vendorx;" in problem.expected


# ---- integers that fit their field; magnitudes within a physical range ----------------------

@pytest.mark.parametrize("key, fits, beyond", [
    ("hal.sim.seed", 2 ** 63 - 1, 2 ** 63),
    ("dsp.period_ns", 100_000_000, 2 ** 64),
    ("actuator.encoder_counts_per_rev", 2 ** 31 - 1, 2 ** 70),
])
def test_an_integer_beyond_int64_is_reported_as_overflow(key, fits, beyond):
    section, _, name = key.rpartition(".")
    context = {"actuator.encoder_counts_per_rev": [     # fewer counts per period
        "actuator.lead_m=1.0", "hal.encoder.max_speed_mps=0.001", "actuator.speed_max_mps=0.001"],
        "dsp.period_ns": SLOW_SERVO[1:]}.get(key, [])
    config = load_config(None, [f"{key}={fits}", *context])
    node = config
    for part in section.split("."):
        node = getattr(node, part)
    assert getattr(node, name) == fits
    (problem,) = problems(f"{key}={beyond}")
    assert problem.key == key and "(overflows a 64-bit integer)" in problem.found


def test_an_integer_beyond_a_float_is_reported_as_overflow():
    (problem,) = problems("platform.mass_kg=" + "9" * 400)
    assert problem.key == "platform.mass_kg"
    assert "(overflows a float)" in problem.found and "(400 characters)" in problem.found
    (array,) = problems("platform.com_m=[0, 0, " + "9" * 400 + "]")
    assert array.key == "platform.com_m" and "overflows a float" in array.found


@pytest.mark.parametrize("key, limit", [
    ("platform.mass_kg", 1e6), ("leg.rod.mass_kg", 1e6), ("actuator.force_peak_n", 1e7),
    ("actuator.speed_max_mps", 100.0), ("world.gravity_mps2", 100.0),
    ("geometry.neutral_height_m", 100.0), ("leg.cylinder.inertia_axial_kgm2", 1e8),
    ("plant.amplifier.brake_force_n", 1e7), ("plant.disturbance.duration_s", 1e7),
])
def test_magnitudes_beyond_a_physical_range_are_refused(key, limit):
    (problem,) = problems(f"{key}={above(limit)!r}")
    assert problem.key == key and f"<= {limit:g}" in problem.expected
    (huge,) = problems(f"{key}=1e300")
    assert huge.key == key and huge.found == "1e+300"


def test_a_huge_joint_coordinate_is_a_range_problem_not_a_singular_pose():
    joints = np.array(load_config().geometry.platform_joints_m)
    joints[0, 0] = 1e200
    (problem,) = problems(f"geometry.platform_joints_m={joints.tolist()}")
    assert problem.key == "geometry.platform_joints_m"
    assert ">= -100 and <= 100 [m]" in problem.expected


def test_an_encoder_jump_of_half_the_counter_range_is_refused():
    assert load_config(None, [f"plant.faults.encoder_jump.counts={-(2 ** 23 - 1)}"])
    (problem,) = problems(f"plant.faults.encoder_jump.counts={2 ** 23}")
    assert problem.key == "plant.faults.encoder_jump.counts"
    assert "<= 8388607" in problem.expected


# ---- the simulated board's numerics against the period --------------------------------------

def test_the_plant_substep_is_at_least_a_microsecond():
    assert load_config(None, ["hal.sim.timestep_s=1e-6"]).hal.sim.timestep_s == 1e-6
    (problem,) = problems("hal.sim.timestep_s=9.99e-7")
    assert problem.key == "hal.sim.timestep_s" and ">= 1e-06" in problem.expected


def test_the_catch_up_covers_a_whole_period():
    slow = SLOW_SERVO
    assert load_config(None, [*slow, "hal.sim.max_catchup_s=0.1"]).hal.sim.max_catchup_s == 0.1
    (problem,) = problems(*slow, "hal.sim.max_catchup_s=0.0999")
    assert problem.key == "hal.sim.max_catchup_s, dsp.period_ns"
    assert "shorter than the 100000000 ns period" in problem.found
    assert load_config(None, [*slow, "hal.sim.max_catchup_s=0.0999", "hal.board=loopback"])


def test_the_disturbance_sine_is_below_half_the_substep_rate():
    sine = "plant.disturbance.sine_force_n=[10, 0, 0]"
    ok = load_config(None, [sine, f"plant.disturbance.sine_frequency_hz={999.999}"])
    assert ok.plant.disturbance.sine_frequency_hz == 999.999         # 0.5 ms substeps
    (problem,) = problems(sine, "plant.disturbance.sine_frequency_hz=1000")
    assert problem.key == "plant.disturbance.sine_frequency_hz, hal.sim.timestep_s"
    assert "< 1000 Hz" in problem.expected
    # no sine, no rule
    assert load_config(None, ["plant.disturbance.sine_frequency_hz=1000"])
