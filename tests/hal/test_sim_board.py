"""The simulated board: power-up, brakes, amplifiers, ADC, and its two ways of keeping time."""

from __future__ import annotations

import numpy as np
import pytest

from hal import VOLTS_PER_CODE, Command, Status, code_to_volts
from shared.errors import ConfigError
from shared.kinematics import Kinematics
from tests.hal.sim_helpers import PERIOD_NS, hold_command, run


def idle(board):
    cmd = Command()
    return lambda fb: cmd


def _driving(board, force_n=300.0, write_ns=0):
    """Activate, read at 0 and write ``force_n`` on every leg at ``write_ns``; the command."""
    board.activate()
    cmd = Command()
    cmd.enable = True
    cmd.force_n[:] = force_n
    board.read(0, PERIOD_NS)
    board.write(write_ns, PERIOD_NS, cmd)
    return cmd


def test_power_up_counts_are_arbitrary_and_the_reference_pose_zeroes_them(make_sim):
    a, b = make_sim("hal.sim.seed=1"), make_sim("hal.sim.seed=2")
    fa, fb = a.read(0, PERIOD_NS), b.read(0, PERIOD_NS)
    assert np.all(fa.raw_counts != fb.raw_counts)
    step = a.config.machine.actuator.metres_per_count
    assert np.allclose(fa.leg_length_m, a.port.plant.leg_lengths(), atol=step)
    assert np.allclose(fb.leg_length_m, fa.leg_length_m, atol=step)


def test_the_plant_powers_up_at_the_reference_pose(make_sim):
    """A reference pose 10 mm off neutral once left every leg reading 0.3-3.8 mm off: the
    plant now powers up there, so the counters read its legs to within a count."""
    board = make_sim("hal.homing.reference_pose=[0.01, 0, 0, 0, 0, 0]")
    fb = board.read(0, PERIOD_NS)
    assert board.port.plant.pose()[0] == pytest.approx(0.01, abs=1e-12)
    step = board.config.machine.actuator.metres_per_count
    assert np.abs(fb.leg_length_m - board.port.plant.leg_lengths()).max() <= step


def test_a_wrong_reference_pose_is_fixed_by_homing(make_sim):
    board = make_sim("hal.sim.power_up_offset=[0, 0, 0.02, 0, 0, 0]")   # not where homing says
    fb = board.read(0, PERIOD_NS)
    true = board.port.plant.leg_lengths()
    assert np.all(true - fb.leg_length_m > 0.01)
    board.home(true)
    assert np.allclose(board.read(0, PERIOD_NS).leg_length_m, true, atol=3e-6)


def test_brakes_hold_the_platform_while_the_drives_are_off(make_sim):
    held, free = make_sim(), make_sim("plant.amplifier.brake_force_n=0")
    for board in (held, free):
        run(board, idle(board), 0, 300)
    start = held.port.plant.pm.neutral_lengths_m
    assert np.abs(held.port.plant.leg_lengths() - start).max() < 10e-6
    assert np.all(start - free.port.plant.leg_lengths() > 1e-3)     # it sinks under gravity


def test_current_monitors_read_the_amplifier_force(make_sim):
    board = make_sim()
    board.activate()
    _, t_ns = run(board, hold_command(board, board.port.plant.leg_lengths().copy()), 0, 50)
    fb = board.read(t_ns, PERIOD_NS)
    force = board.port.amplifiers.force_n
    expected = force / board.config.plant.amplifier.force_per_amp_n_per_a
    lsb_a = VOLTS_PER_CODE * board.config.hal.scaling.current_per_volt_a_per_v
    assert np.all(np.abs(fb.motor_current_a - expected) < 5 * lsb_a)
    assert np.all(fb.motor_current_a > 1.0)


def test_amplifier_gain_saturation_and_lag(make_sim):
    # 70 N/V x 10 V reaches a true peak of 700 N, not 720 N (the loader refuses that).
    board = make_sim("plant.amplifier.lag_s=0.01", "plant.amplifier.force_per_volt_n_per_v=70",
                     "plant.actuator.force_peak_n=700")
    board.activate()
    cmd = Command()
    cmd.enable = True
    cmd.force_n[:] = [100, -100, 0, 0, 0, 0]
    board.read(0, PERIOD_NS)
    board.write(0, PERIOD_NS, cmd)
    volts = board.read(PERIOD_NS, PERIOD_NS).dac_v[:2]
    target = 70.0 * volts
    assert np.allclose(board.port.amplifiers.force_n[:2], target * (1 - np.exp(-0.1)), rtol=1e-9)
    cmd.force_n[:] = 5000.0
    board.write(PERIOD_NS, PERIOD_NS, cmd)
    assert np.allclose(board.port.amplifiers.target_n,
                       min(70.0 * code_to_volts(board.dac.code_high), 700.0))


def test_lockstep_advances_exactly_one_period_per_write(make_sim):
    board = make_sim()
    for t_ns in (0, 7, 5_000_000, 5_000_001):      # t_ns plays no part in plant time
        board.read(t_ns, PERIOD_NS)
        board.write(t_ns, PERIOD_NS, Command())
    assert board.port.plant.time_ns == 4 * PERIOD_NS
    board.read(10 * PERIOD_NS, PERIOD_NS)
    assert board.port.plant.time_ns == 4 * PERIOD_NS


def test_realtime_plant_is_at_each_calls_own_time(make_sim):
    """Lazy: a read or write advances the plant to its own t_ns, never beyond; so the read
    at t sees the machine at t, not a period ahead, whatever the compute delay."""
    t_open = 1_000_000_000
    board = make_sim(t_ns=t_open, timing="realtime")
    board.activate()                                  # the plant's clock starts at t_open
    plant, t = board.port.plant, t_open
    for late_ns, compute_ns in ((0, 100_000), (0, 600_000), (2_300_000, 300_000), (0, 0)):
        t += late_ns                                  # the third tick comes 2.3 ms late
        board.read(t, PERIOD_NS)
        assert plant.time_ns == t - t_open
        board.write(t + compute_ns, PERIOD_NS, Command())
        assert plant.time_ns == t + compute_ns - t_open
        t += PERIOD_NS


def test_realtime_a_command_written_late_acts_only_from_its_write_time(make_sim):
    """Both boards read at 0 (drives off, brakes on) and command 400 N a leg; one writes at
    0, the other 0.6 ms later (its compute delay). At 1 ms the late one has pushed for 0.4 ms
    instead of 1 ms: its legs move at about 0.4 of the speed, and not at all before."""
    rates = []
    for write_ns in (0, 600_000):
        board = make_sim(timing="realtime")
        _driving(board, 400.0, write_ns)
        assert np.abs(board.port.plant.leg_rates()).max() < 1e-4     # nothing acted yet
        board.read(PERIOD_NS, PERIOD_NS)
        rates.append(board.port.plant.leg_rates().mean())
    assert rates[0] > 0.005
    assert rates[1] / rates[0] == pytest.approx(0.4, abs=0.05)


def test_a_late_tick_holds_the_old_force_longer(make_sim):
    """In realtime the previous command acts during the lateness, as on the machine."""
    ends = []
    for late_ns in (0, 4_000_000):
        board = make_sim("hal.watchdog.timeout_s=0.02", timing="realtime")
        cmd = _driving(board, 400.0)                 # pushes every leg out
        cmd.force_n[:] = 0.0
        t = PERIOD_NS + late_ns
        board.read(t, PERIOD_NS)
        board.write(t, PERIOD_NS, cmd)
        board.read(t + PERIOD_NS, PERIOD_NS)
        ends.append(board.port.plant.leg_rates().mean())
    # about (400 N - weight share - friction) x 4 ms / 20 kg = 0.04 m/s faster
    assert ends[1] > ends[0] + 0.02


def test_realtime_watchdog_bites_inside_a_long_gap(make_sim):
    board = make_sim(timing="realtime")
    _driving(board)
    fb = board.read(50_000_000, PERIOD_NS)          # the loop stalls for 50 ms
    assert fb.status & Status.WATCHDOG and np.all(fb.dac_v == 0.0)
    assert board.port.plant.time_ns == 50_000_000
    assert board.port.bitten_at_ns == round(board.config.hal.watchdog.timeout_s * 1e9)
    assert board.port.amplifiers.active_mask == 0   # drives off, brakes on


def test_realtime_catch_up_is_bounded(make_sim):
    board = make_sim("hal.sim.max_catchup_s=0.1", timing="realtime")
    board.activate()
    board.read(0, PERIOD_NS)
    board.write(0, PERIOD_NS, Command())
    board.read(2_000_000_000, PERIOD_NS)             # the host took the CPU for 2 s
    assert board.port.plant.time_ns == 100_000_000
    assert board.port.skipped_ns == 2_000_000_000 - 100_000_000
    board.read(2_001_000_000, PERIOD_NS)             # and the plant follows t_ns again
    assert board.port.plant.time_ns == 101_000_000


def test_adc_noise(make_sim):
    noisy, quiet = make_sim("plant.adc.noise_rms_v=0.02"), make_sim("plant.adc.noise_rms_v=0")
    spare = np.array([noisy.read(0, PERIOD_NS).adc_v[6:].copy() for _ in range(300)])
    assert 0.015 < spare.std() < 0.025 and abs(spare.mean()) < 0.005
    assert np.all(quiet.read(0, PERIOD_NS).adc_v == 0.0)


def test_config_disturbance_pushes_the_platform(make_sim):
    drifts = []
    for force in (0, 300):
        board = make_sim(f"plant.disturbance.force_n=[{force}, 0, 0]",
                         "plant.disturbance.start_s=0.1", "plant.disturbance.duration_s=0.2")
        board.activate()
        command_of = hold_command(board, board.port.plant.leg_lengths().copy(), kp=1e5)
        run(board, command_of, 0, 250)
        drifts.append(board.port.plant.pose()[0])
    # Measured 6.697 mm (a frictionless plant: 7.023 mm, 4.9 % more): 1.5 % margin.
    assert abs(drifts[0]) < 5e-6 and drifts[1] == pytest.approx(6.697e-3, rel=0.015)


def test_plant_truth_matches_the_kinematics(make_sim):
    board = make_sim("hal.sim.power_up_offset=[0.01, 0, -0.01, 0, 0.02, 0]")
    pose = board.port.plant.pose()
    assert pose == pytest.approx([0.01, 0, -0.01, 0, 0.02, 0], abs=1e-12)
    lengths = Kinematics(board.config.plant.machine.geometry).leg_lengths(pose)
    assert np.allclose(board.port.plant.leg_lengths(), lengths, atol=1e-12)


def test_a_diverged_plant_is_an_io_error_not_an_exception(make_sim, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)                      # MuJoCo writes MUJOCO_LOG.TXT here
    board = make_sim()
    board.activate()
    cmd = Command()
    cmd.enable = True
    board.port.plant.data.qvel[:] = 1e12             # blow the simulation up
    fb, _ = run(board, lambda fb: cmd, 0, 3)
    assert fb.status & Status.IO_ERROR


def test_realtime_watchdog_bites_when_a_call_lands_exactly_on_its_deadline(make_sim):
    board = make_sim("hal.watchdog.timeout_s=0.005", timing="realtime")
    timeout_ns = round(board.config.hal.watchdog.timeout_s * 1e9)
    _driving(board)
    fb = board.read(timeout_ns, PERIOD_NS)           # exactly at the deadline
    assert fb.status & Status.WATCHDOG and np.all(fb.dac_v == 0.0)
    assert board.port.bitten_at_ns == timeout_ns
    fb = board.read(20_000_000, PERIOD_NS)           # and later: still bitten, drives off
    assert fb.status & Status.WATCHDOG and fb.amp_enabled == 0
    assert board.port.amplifiers.active_mask == 0
    assert abs(board.port.plant.leg_rates()).max() < 1e-3     # braked, not driven


@pytest.mark.parametrize("mode", ["realtime", "lockstep"])
def test_a_write_exactly_on_the_deadline_comes_too_late(make_sim, mode):
    board = make_sim(timing=mode)
    cmd = _driving(board)
    board.write(round(board.config.hal.watchdog.timeout_s * 1e9), PERIOD_NS, cmd)
    fb = board.read(board.port.plant.time_ns, PERIOD_NS)
    assert fb.status & Status.WATCHDOG and np.all(fb.dac_v == 0.0)


@pytest.mark.parametrize("mode", ["realtime", "lockstep"])
def test_watchdog_with_the_shortest_timeout_bites_in_a_stall(make_sim, mode):
    """Two periods, the least the config allows (timeout == period would bite a punctual
    loop: a write exactly on the deadline is too late)."""
    board = make_sim("hal.watchdog.timeout_s=0.002", timing=mode)
    _driving(board)
    fb = board.read(100 * PERIOD_NS, PERIOD_NS)      # the loop stalls for 100 ms
    assert fb.status & Status.WATCHDOG and np.all(fb.dac_v == 0.0)
    if mode == "realtime":
        assert board.port.bitten_at_ns == 2 * PERIOD_NS  # at its time, inside the catch-up
        assert abs(board.port.plant.leg_rates()).max() < 1e-3


def test_realtime_watchdog_counts_the_skipped_part_of_a_gap(make_sim):
    """The watchdog measures the caller's time, skipped or not: a deadline in the part of a
    gap beyond max_catchup bites where the simulated part ends."""
    board = make_sim("hal.sim.max_catchup_s=0.002", timing="realtime")
    _driving(board)
    fb = board.read(100 * PERIOD_NS, PERIOD_NS)      # deadline 5 ms, simulated only 2 ms
    assert fb.status & Status.WATCHDOG and board.port.bitten_at_ns == 2 * PERIOD_NS
    board = make_sim("hal.sim.max_catchup_s=0.01", "hal.watchdog.timeout_s=0.05",
                     timing="realtime")
    _driving(board)
    assert not board.read(30 * PERIOD_NS, PERIOD_NS).status & Status.WATCHDOG   # 20 ms lost
    assert not board.read(40 * PERIOD_NS, PERIOD_NS).status & Status.WATCHDOG
    assert board.read(50 * PERIOD_NS, PERIOD_NS).status & Status.WATCHDOG       # 50 ms on
    assert board.port.bitten_at_ns == 30 * PERIOD_NS


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_a_huge_period_is_clamped_to_max_catchup(make_sim, mode):
    """period_ns = 2 s (a unit slip): no call simulates more than max_catchup_s."""
    board = make_sim("hal.sim.max_catchup_s=0.1", timing=mode)
    board.write(0, 2_000_000_000, Command())
    if mode == "lockstep":
        assert board.port.plant.time_ns == 100_000_000
        assert board.port.skipped_ns == 1_900_000_000
    else:                                   # a write never advances beyond its own t_ns
        assert board.port.plant.time_ns == 0 and board.port.skipped_ns == 0


def test_an_initial_pose_outside_the_true_stroke_is_a_config_error(make_sim):
    with pytest.raises(ConfigError) as info:
        make_sim("hal.sim.power_up_offset=[0, 0, 5, 0, 0, 0]")
    (problem,) = info.value.problems
    assert problem.key == "hal.sim.power_up_offset"
    assert "leg 1 5.556 m" in problem.found and "0.51..0.71 m of the plant" in problem.expected
    high = "hal.sim.power_up_offset=[0, 0, 0.14, 0, 0, 0]"       # legs 0.73 m: beyond 0.71 m
    with pytest.raises(ConfigError, match="hal.sim.power_up_offset"):
        make_sim(high)
    board = make_sim(high, "plant.geometry.leg_length_max_m=0.75")   # the true stroke counts
    assert board.port.plant.pose()[2] == pytest.approx(0.14)
