"""Each injected fault of the simulated board, seen at the board's outputs (its Feedback)."""

from __future__ import annotations

import numpy as np
import pytest

from hal import STICKY, Command, Status, volts_to_code
from shared.errors import StartupError
from tests.hal.sim_helpers import PERIOD_NS, hold_command, run


def holding(board, kp=2e5):
    board.activate()
    return hold_command(board, board.port.plant.leg_lengths().copy(), kp=kp)


@pytest.mark.parametrize("source", ["api", "config"])
def test_encoder_jump(make_sim, source):
    extra = (["plant.faults.encoder_jump.enabled=true", "plant.faults.encoder_jump.leg=2",
              "plant.faults.encoder_jump.counts=-1500", "plant.faults.encoder_jump.at_s=0.02"]
             if source == "config" else [])
    board = make_sim(*extra)
    if source == "api":
        board.port.inject.encoder_jump(leg=2, counts=-1500, at_s=0.02)
    before, t_ns = run(board, lambda fb: Command(), 0, 15)
    before_counts, before_l = before.counts.copy(), before.leg_length_m.copy()
    fb, _ = run(board, lambda fb: Command(), t_ns, 15)
    assert (fb.counts - before_counts).tolist() == [0, -1500, 0, 0, 0, 0]
    step = board.config.machine.actuator.metres_per_count
    assert fb.leg_length_m[1] - before_l[1] == pytest.approx(-1500 * step)
    assert fb.status & Status.ENCODER and fb.encoder_fault_mask == 0b10
    assert board.port.plant.leg_lengths()[1] == pytest.approx(before_l[1], abs=3 * step)


def test_encoder_freeze(make_sim):
    board = make_sim("plant.amplifier.brake_force_n=0")     # the platform sinks meanwhile
    board.port.inject.encoder_freeze(leg=5)
    first, t_ns = run(board, lambda fb: Command(), 0, 2)
    frozen = first.raw_counts.copy()
    fb, _ = run(board, lambda fb: Command(), t_ns, 100)
    moved = fb.raw_counts != frozen
    assert moved.tolist() == [True, True, True, True, False, True]
    true_drop = first.leg_length_m[4] - board.port.plant.leg_lengths()[4]
    assert true_drop > 1e-3 and fb.leg_length_m[4] == first.leg_length_m[4]
    assert fb.status & Status.ENCODER == 0      # nothing a counter alone can tell


def test_stuck_dac(make_sim):
    board = make_sim("plant.faults.dac_stuck.enabled=true", "plant.faults.dac_stuck.channel=3",
                     "plant.faults.dac_stuck.volts=1.5", "plant.faults.dac_stuck.at_s=0.005")
    command_of = holding(board)
    fb, t_ns = run(board, command_of, 0, 4)
    assert fb.dac_v[3] != pytest.approx(1.5, abs=0.01)
    fb, t_ns = run(board, command_of, t_ns, 10)
    fb = board.read(t_ns, PERIOD_NS)
    assert fb.dac_v[3] == pytest.approx(1.5, abs=0.005)
    assert board.dac_codes[3] != volts_to_code(1.5)    # the write asked for else
    amps = 1.5 * 72.0 / board.config.plant.amplifier.force_per_amp_n_per_a
    assert fb.motor_current_a[3] == pytest.approx(amps, abs=0.05)   # the drive follows the pin
    board.deactivate(t_ns)                                   # stuck even against the zeroing
    assert board.read(t_ns, PERIOD_NS).dac_v[3] == pytest.approx(1.5, abs=0.005)


def test_amplifier_fault_latches_until_reset(make_sim):
    board = make_sim()
    command_of = holding(board)
    _, t_ns = run(board, command_of, 0, 5)
    board.port.inject.amplifier_fault(leg=4)
    fb, t_ns = run(board, command_of, t_ns, 3)
    fb = board.read(t_ns, PERIOD_NS)
    assert fb.status & Status.AMPLIFIER and fb.amp_fault_mask == 0b1000
    assert fb.amp_enabled == 0b110111
    assert abs(fb.motor_current_a[3]) < 0.05 and np.all(np.abs(np.delete(
        fb.motor_current_a, 3)) > 0.5)
    board.deactivate(t_ns)
    board.reset_faults(t_ns)
    board.activate()
    fb, t_ns = run(board, command_of, t_ns, 3)
    fb = board.read(t_ns, PERIOD_NS)
    assert fb.status & STICKY == 0
    assert fb.amp_fault_mask == 0 and fb.amp_enabled == 0b111111


@pytest.mark.parametrize("source", ["api", "config"])
def test_extra_disturbance(make_sim, source):
    extra = (["plant.disturbance.force_n=[0, 0, -400]",
              "plant.disturbance.start_s=0.02", "plant.disturbance.duration_s=0.1"]
             if source == "config" else [])
    board = make_sim(*extra)
    command_of = holding(board, kp=1e5)
    _, t_ns = run(board, command_of, 0, 20)
    quiet = np.abs(board.port.plant.pose()).max()
    if source == "api":
        board.port.inject.disturbance(force_n=[0, 0, -400], duration_s=0.1)
    fb, t_ns = run(board, command_of, t_ns, 80)
    ((applied_ns, kind, args),) = board.port.inject.log        # both paths are logged
    assert kind == "disturbance" and applied_ns == 20 * PERIOD_NS
    assert list(args[0]) == [0, 0, -400] and args[-1] == 100_000_000
    lengths = board.port.plant.pm.neutral_lengths_m
    sag = lengths - fb.leg_length_m
    assert np.all(sag > 400e-6)            # ~67 N a leg against kp = 1e5 N/m: ~0.6 mm
    assert quiet < 5e-6
    fb, t_ns = run(board, command_of, t_ns, 300)            # and recover once it is gone,
    # coming back from below without overshoot, each leg sticks near the edge of the friction
    # band, friction / kp = 0.1 mm below (measured 0.96..0.98 of it; frictionless: 0.04)
    edge = board.config.plant.coulomb_friction_n / 1e5
    short = lengths - fb.leg_length_m
    assert np.all((0.8 * edge < short) & (short < 1.2 * edge)) and edge.max() < sag.min()


def test_faults_are_logged_with_their_plant_time(make_sim):
    board = make_sim()
    board.port.inject.encoder_jump(1, 10, at_s=0.0035)
    run(board, lambda fb: Command(), 0, 6)
    ((t_ns, kind, _),) = board.port.inject.log
    assert kind == "encoder_jump" and t_ns == 4 * PERIOD_NS     # the first read after 3.5 ms


def test_bad_fault_arguments_are_refused(make_sim):
    board = make_sim()
    with pytest.raises(ValueError, match="leg"):
        board.port.inject.encoder_jump(0, 10)
    with pytest.raises(ValueError, match="channel"):
        board.port.inject.dac_stuck(8, 1.0)


def test_encoder_plausibility_allows_a_period_whatever_the_callers_t_ns(make_sim):
    """Lockstep with t_ns standing still (or going back): the platform sinks at ~0.4 m/s
    (no brakes) and moves a period's worth per cycle; no counter is flagged for it."""
    board = make_sim("plant.amplifier.brake_force_n=0")
    for k in range(60):
        t_ns = 0 if k < 40 else -k * PERIOD_NS
        fb = board.read(t_ns, PERIOD_NS)
        board.write(t_ns, PERIOD_NS, Command())
    assert board.port.plant.leg_rates().mean() < -0.2      # it really moves
    assert fb.status & Status.ENCODER == 0 and fb.encoder_fault_mask == 0
    board.port.inject.encoder_jump(3, 1500)                # a real jump is still seen
    fb = board.read(t_ns, PERIOD_NS)
    assert fb.status & Status.ENCODER and fb.encoder_fault_mask == 0b100


def test_a_dac_stuck_from_power_up_refuses_to_configure(make_sim):
    with pytest.raises(StartupError, match=r"outputs are not at rest: DAC readback \[1.5,"):
        make_sim("plant.faults.dac_stuck.enabled=true", "plant.faults.dac_stuck.volts=1.5")
