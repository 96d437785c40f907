"""Motion supervision (issue 17): following error, DAC readback, force without motion, a frozen
counter. Each finding provoked on the servo tick with synthetic feedback at exactly its limit
and one step beyond, then the two the simulated board can inject, in lock-step."""

from __future__ import annotations

import numpy as np
import pytest

from dsp_node import _kernels as K
from shared.config import load_config
from shared.dpram import Command, CommandResult
from shared.servo_states import Fault, ServoState
from tests.dsp_node.lockstep import run
from tests.dsp_node.test_supervisor import PERIOD_NS, Rig

S = ServoState
UNCONTROLLABLE = Fault.DAC_READBACK | Fault.ENCODER_FROZEN | Fault.FORCE_NO_MOTION


@pytest.fixture()
def rig(config):
    r = Rig(config)
    r.tick()
    r.running()
    return r


def moving(rig, n, speed_mps, leg_rate_mps=None, error_m=0.0):
    """``n`` ticks with every leg's setpoint moving at ``speed_mps``; the legs ``error_m``
    from it, or (``leg_rate_mps`` given) moving at that rate from where they are."""
    for _ in range(n):
        rig.sp["l_d_m"] = rig.sp["l_d_m"] + speed_mps * PERIOD_NS * 1e-9
        rig.sp["l_dot_d_mps"] = speed_mps
        rig.fb["leg_length_m"] = rig.sp["l_d_m"] + error_m if leg_rate_mps is None else (
            rig.fb["leg_length_m"] + leg_rate_mps * PERIOD_NS * 1e-9)
        rig.tick()


def _tick_with_dac(rig, volts):
    """One tick whose board reads back ``volts`` on leg 1's DAC (the others as written)."""
    cmd = rig.core.command
    rig.fb["status"] = 0
    rig.fb["dac_v"][:6] = cmd["force_n"] / rig.volts_n if cmd["enable"] else 0.0
    rig.fb["dac_v"][0] = volts
    rig.sp["tick"] = rig.tick_no
    rig.core.step(rig.fb, rig.sp, None, rig.word, True, rig.t_ns)
    rig.check_command()
    rig.t_ns += PERIOD_NS
    rig.tick_no += 1


def _off(rig):
    assert not rig.core.enable and not rig.core.command["enable"]
    assert not rig.core.force_n.any()


# ---- following error: the limit scales with the setpoint speed ---------------------------

def _ferror_limit(rig, speed):
    lim, vmax = rig.limits, rig.core._par[K.P_VMAX]
    return min(lim.min_ferror_m + (lim.ferror_m - lim.min_ferror_m) * speed / vmax,
               lim.ferror_m)


@pytest.mark.parametrize("share", [0.0, 0.5, 1.0, 2.0])
def test_a_following_error_at_its_limit_runs_and_beyond_it_stops(rig, config, share):
    speed = share * config.actuator.speed_max_mps
    limit = _ferror_limit(rig, speed)
    moving(rig, 3, speed, error_m=limit * (1 - 1e-6))
    assert rig.state is S.RUNNING and not rig.core.faults & Fault.FOLLOWING_ERROR
    moving(rig, 1, speed, error_m=limit * (1 + 1e-6))
    # Recoverable: the ramped stop (amplifiers on), not a FAULT.
    assert rig.state is S.STOPPING and rig.core.faults & Fault.FOLLOWING_ERROR
    assert rig.core.enable


def test_the_following_error_limit_is_ferror_at_full_speed_and_min_ferror_at_rest(rig, config):
    sup = config.supervisor
    assert _ferror_limit(rig, 0.0) == sup.min_ferror_m
    assert _ferror_limit(rig, config.actuator.speed_max_mps) == sup.ferror_m


def test_a_following_error_in_hold_stops_too(rig):
    assert rig.send(Command.HOLD) == CommandResult.ACCEPTED
    assert rig.state is S.HOLD
    rig.fb["leg_length_m"] = rig.core.hold_l_m + rig.limits.min_ferror_m * 1.01
    rig.tick()
    assert rig.state is S.STOPPING and rig.core.faults & Fault.FOLLOWING_ERROR


# ---- the DAC readback against the command ------------------------------------------------

@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_a_dac_readback_at_the_tolerance_runs_and_beyond_it_faults(rig, sign):
    moving(rig, 2, 0.0)
    written = rig.core.command["force_n"][0] / rig.volts_n
    tol = rig.limits.dac_tolerance_v
    _tick_with_dac(rig, written + sign * tol * (1 - 1e-9))
    assert rig.state is S.RUNNING and not rig.core.faults & Fault.DAC_READBACK
    written = rig.core.command["force_n"][0] / rig.volts_n
    _tick_with_dac(rig, written + sign * tol * (1 + 1e-6))
    # Uncontrollable: amplifiers off and brakes on at once, no ramp through STOPPING.
    assert rig.state is S.FAULT and rig.core.faults & Fault.DAC_READBACK
    _off(rig)


def test_the_dac_is_not_compared_when_nothing_was_written(config):
    """IDLE (amplifiers off) and the first armed tick read back 0 V whatever the law asks."""
    r = Rig(config)
    r.tick()
    _tick_with_dac(r, 3.0)                       # IDLE: not compared
    assert r.state is S.IDLE and not r.core.faults
    assert r.send(Command.ARM) == CommandResult.ACCEPTED
    assert r.state is S.ARMED
    _tick_with_dac(r, r.core.command["force_n"][0] / r.volts_n)
    assert r.state is S.ARMED and not r.core.faults


# ---- a frozen counter while the setpoint moves ---------------------------------------------

def test_a_counter_frozen_for_frozen_ticks_faults_at_exactly_that_tick(rig, config):
    speed = 2 * config.supervisor.frozen_speed_mps
    moving(rig, 2, speed)
    n = rig.limits.frozen_ticks
    moving(rig, n - 1, speed, leg_rate_mps=0.0)
    assert rig.state is S.RUNNING, Fault(rig.core.faults)
    moving(rig, 1, speed, leg_rate_mps=0.0)
    assert rig.state is S.FAULT and rig.core.faults & Fault.ENCODER_FROZEN
    _off(rig)


def test_a_counter_still_while_the_setpoint_creeps_is_not_frozen(rig, config):
    """At exactly frozen_speed_mps (not above) a counter may stand still: a slow leg moves
    less than a count a tick."""
    speed = config.supervisor.frozen_speed_mps
    moving(rig, 3 * rig.limits.frozen_ticks, speed, leg_rate_mps=0.0)
    assert not rig.core.faults & Fault.ENCODER_FROZEN


def test_a_count_resets_the_frozen_run(rig, config):
    speed = 2 * config.supervisor.frozen_speed_mps
    n = rig.limits.frozen_ticks
    for _ in range(3):
        moving(rig, n - 1, speed, leg_rate_mps=0.0)
        moving(rig, 1, speed, leg_rate_mps=speed * 50)       # it counted
    assert not rig.core.faults & Fault.ENCODER_FROZEN


# ---- the force at the limit while the error grows -----------------------------------------

def _pushing(rig, n, growth_m):
    """``n`` ticks with a setpoint acceleration beyond what the peak force gives and the
    legs' error growing ``growth_m`` a tick."""
    rig.sp["l_dd_d_mps2"] = 500.0
    for _ in range(n):
        rig.fb["leg_length_m"] = rig.fb["leg_length_m"] - growth_m
        rig.tick()


def test_the_peak_force_while_the_error_grows_faults_after_no_motion_ticks(rig):
    n = rig.limits.no_motion_ticks
    _pushing(rig, n - 1, 1e-6)
    assert rig.state is S.RUNNING, Fault(rig.core.faults)
    _pushing(rig, 1, 1e-6)
    assert rig.state is S.FAULT and rig.core.faults & Fault.FORCE_NO_MOTION
    _off(rig)


def test_the_peak_force_with_the_error_steady_is_saturation_not_a_dead_leg(rig):
    _pushing(rig, 3 * rig.limits.no_motion_ticks, 0.0)
    assert not rig.core.faults & Fault.FORCE_NO_MOTION


# ---- what does not fire ---------------------------------------------------------------------

def test_nothing_fires_with_the_amplifiers_off(config):
    r = Rig(config)
    r.tick()
    r.fb["leg_length_m"] = r.l0 + 0.5
    _tick_with_dac(r, 5.0)
    r.tick(3 * r.limits.frozen_ticks)
    assert r.state is S.IDLE and not r.core.faults & (UNCONTROLLABLE | Fault.FOLLOWING_ERROR)


def test_a_fault_of_the_motion_leaves_fault_only_by_a_reset(rig):
    _tick_with_dac(rig, 9.0)
    assert rig.state is S.FAULT
    assert rig.send(Command.ARM) == CommandResult.REFUSED
    assert rig.state is S.FAULT
    assert rig.send(Command.STOP) == CommandResult.ACCEPTED
    assert rig.state is S.IDLE and not rig.core.faults


# ---- on the simulated board, in lock-step ---------------------------------------------------

def _injected(overrides, at_tick, config):
    cfg = load_config(overrides=[*overrides, f"plant.faults.{overrides[0].split('.')[2]}"
                                 f".at_s={at_tick * config.dsp.period_ns * 1e-9}"])
    return run(cfg, n_ticks=at_tick + 120, move_ticks=250)


@pytest.mark.parametrize("overrides, fault", [
    (["plant.faults.encoder_freeze.enabled=true"], Fault.ENCODER_FROZEN),
    (["plant.faults.dac_stuck.enabled=true", "plant.faults.dac_stuck.volts=0.0"],
     Fault.DAC_READBACK),
    (["plant.faults.dac_stuck.enabled=true", "plant.faults.dac_stuck.volts=10.0"],
     Fault.DAC_READBACK),
])
def test_an_injected_fault_mid_move_cuts_the_drives_within_the_limit(config, overrides, fault):
    """Mid-move (the legs moving fastest): FAULT naming the fault within frozen_ticks + 2 of
    the injection, amplifiers off from then on, the true legs no more than 3 mm from where
    they were."""
    at = 20 + 125
    trace = _injected(overrides, at, config)
    fb = trace["feedback"]
    faulted = np.flatnonzero(fb["state"] == S.FAULT)
    assert len(faulted) and int(fb["faults"][faulted[0]]) & fault, Fault(int(fb["faults"][-1]))
    limit = config.supervisor.frozen_ticks + 2
    assert at <= faulted[0] <= at + limit
    assert (fb["state"][faulted[0]:] == S.FAULT).all()
    assert not fb["u_n"][faulted[0]:].any()
    moved = np.abs(trace["true_l_m"][at:] - trace["true_l_m"][at]).max()
    assert moved <= 3e-3
