"""The servo tick's one compiled call (dsp_node._kernels.servo_tick): its quiet-tick shortcut
agrees with the supervisor's full check, the path for another law or estimator gives the
same tick bit for bit, and a served tick compiles nothing."""

from __future__ import annotations

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from numba.core import event

from dsp_node import ServoCore, SlidingModeGains, SlidingModeLaw
from dsp_node import _kernels as K
from dsp_node._kernels import quiet_tick
from dsp_node._supervisor import RUNNING, Supervisor, SupervisorLimits
from hal import Status
from shared.dpram import Command
from tests.dsp_node.test_supervisor import PERIOD_NS, Rig, fresh_model


def _params(limits: SupervisorLimits) -> np.ndarray:
    par = np.zeros(K.P_N)
    par[K.P_STALE], par[K.P_MAX_AGE] = limits.stale_ticks, limits.max_age_ticks
    par[K.P_ALLOW], par[K.P_PERIOD] = limits.overrun_allowance, PERIOD_NS
    return par


@settings(max_examples=300, deadline=None)
@given(status=st.sampled_from([0, int(Status.IO_ERROR), int(Status.WATCHDOG),
                               int(Status.SATURATED), int(Status.NOT_ACTIVE)]),
       pc_alive=st.booleans(), has_sp=st.booleans(), model_age=st.integers(-1, 300),
       outside=st.booleans(), limited=st.booleans(), lateness=st.integers(0, 20 * PERIOD_NS),
       sat=st.integers(0, 3), lost=st.integers(0, 3),
       motion=st.sampled_from([0, K.FERROR, K.DAC_BAD, K.FROZEN, K.NO_MOTION]))
def test_a_quiet_tick_is_exactly_what_check_does_when_nothing_happens(
        config, status, pc_alive, has_sp, model_age, outside, limited, lateness, sat, lost,
        motion):
    limits = SupervisorLimits(config.supervisor, config.machine, PERIOD_NS)
    assume(sat < limits.saturation_ticks - 1 and lost < limits.pc_lost_stop_ticks)
    sup = Supervisor(limits)
    sup.state, sup._sat_ticks, sup._pc_lost_ticks = RUNNING, sat, lost
    sup.check(status, pc_alive, has_sp, model_age, outside, limited, 0.5, lateness // PERIOD_NS,
              False, motion)
    untouched = (sup.state == RUNNING and sup.faults == 0 and not sup.entered
                 and sup._sat_ticks == 0 and sup._pc_lost_ticks == 0)
    quiet = quiet_tick(True, status, pc_alive, has_sp, model_age, outside, limited, lateness,
                       _params(limits), motion)
    assert quiet == untouched


class _OtherLaw(SlidingModeLaw):
    """The same law under another type: the servo takes its generic path (three calls)."""


def test_the_generic_path_gives_the_fused_tick_bit_for_bit(config):
    fused = Rig(config)
    generic = Rig(config)
    generic.core = ServoCore(config, controller=_OtherLaw(
        SlidingModeGains.of(config.control), config.actuator.force_peak_n))
    rng = np.random.default_rng(3)
    for rig in (fused, generic):
        rig.tick()
        rig.running()
    dyn = fresh_model(fused, g_n=np.full(6, 300.0))
    for k in range(60):
        step = rng.normal(0.0, 2e-4, 6)
        for rig in (fused, generic):
            rig.sp["l_dd_d_mps2"] = np.sin(k / 7.0)
            rig.fb["leg_length_m"] = rig.fb["leg_length_m"] + step
            rig.tick(dyn=dyn if k % 3 == 0 else None, sp=k != 40)
        assert fused.core.telemetry.tobytes() == generic.core.telemetry.tobytes(), k
    assert fused.core.state == generic.core.state


def test_serving_ticks_compiles_nothing(config):
    rig = Rig(config)
    rig.tick()
    rig.running()
    with event.install_recorder("numba:compile") as recorder:
        rig.tick(20, dyn=fresh_model(rig))
        rig.tick(5, sp=False)                       # FIFO underflow: HOLD
        rig.send(Command.RUN)
        rig.tick(5, status=int(Status.ENCODER))     # a board fault: FAULT
        rig.send(Command.STOP)
    assert recorder.buffer == []


def test_a_law_replaced_after_construction_is_the_one_used(config):
    """The fused call carries the gains of the law the core was built with: a law put in
    later (other gains) must still be the one that acts."""
    from shared.config import load_config

    other = load_config(overrides=["control.k_n_per_kg=4.0", "control.lambda_rad_s=30.0"])
    built, replaced = Rig(other), Rig(config)
    replaced.core.law = SlidingModeLaw(SlidingModeGains.of(other.control),
                                       other.actuator.force_peak_n)
    for rig in (built, replaced):
        rig.tick()
        rig.running()
        rig.fb["leg_length_m"] = rig.fb["leg_length_m"] + 1e-4
        rig.tick(5)
    assert np.abs(built.core.telemetry["u_request_n"]).max() > 0
    assert built.core.telemetry.tobytes() == replaced.core.telemetry.tobytes()


def test_the_supervisor_reads_the_kernels_motion_bits():
    """_supervisor's M_* are the kernel's bits (declared twice: the kernels import nothing of
    the supervisor)."""
    from dsp_node import _supervisor as S

    assert (S.M_FERROR, S.M_DAC, S.M_FROZEN, S.M_NO_MOTION) == (
        K.FERROR, K.DAC_BAD, K.FROZEN, K.NO_MOTION)
    assert K.MOTION == S.M_FERROR | S.M_DAC | S.M_FROZEN | S.M_NO_MOTION
