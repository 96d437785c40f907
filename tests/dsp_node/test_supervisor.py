"""Every supervisor transition, provoked on the servo tick with synthetic board feedback."""

from __future__ import annotations

import numpy as np
import pytest

from dsp_node import ServoCore
from hal import Status
from shared.dpram import Command, CommandResult, pack_command
from shared.records import BOARD_FEEDBACK, DYNAMICS, SETPOINT
from shared.servo_states import Fault, ServoState

S = ServoState
PERIOD_NS = 1_000_000


class Rig:
    """A ServoCore fed by hand: ``tick(...)`` one step; ``send(Command)`` a new command."""

    def __init__(self, config):
        self.core = ServoCore(config)
        self.fb = np.zeros((), BOARD_FEEDBACK)
        self.l0 = config.geometry.leg_lengths_m()
        self.fb["leg_length_m"] = self.l0
        self.word, self.serial, self.t_ns, self.tick_no = 0, 0, 0, 0
        self.sp = np.zeros((), SETPOINT)
        self.sp["l_d_m"] = self.l0
        self.limits = self.core.supervisor.limits
        self.volts_n = config.hal.scaling.force_per_volt_n_per_v

    def send(self, command: Command) -> int:
        self.serial += 1
        self.word = pack_command(self.serial, command)
        self.tick()
        return self.core.ack_result

    def tick(self, n: int = 1, sp=True, dyn=None, alive=True, status=0, lateness_ns=0,
             rate_mps=0.0):
        for _ in range(n):
            self.fb["status"] = status
            # The DAC reads back the last write, as a board's does (quantisation aside).
            cmd = self.core.command
            self.fb["dac_v"][:6] = cmd["force_n"] / self.volts_n if cmd["enable"] else 0.0
            self.fb["leg_length_m"] = self.fb["leg_length_m"] + rate_mps * 1e-3
            use = None
            if sp and self.core.wants_setpoint(self.word):
                self.sp["tick"] = self.tick_no
                use = self.sp
            self.core.step(self.fb, use, dyn, self.word, alive, self.t_ns, lateness_ns)
            self.check_command()
            self.t_ns += PERIOD_NS
            self.tick_no += 1

    def check_command(self):
        """The board command the core hands the shell is the tick's: its forces and enable,
        on every path (the compiled tick, the supervisor switching the amplifiers, a fault)."""
        core = self.core
        assert np.array_equal(core.command["force_n"], core.force_n, equal_nan=True)
        assert bool(core.command["enable"]) == core.enable
        assert not core.command["aux_v"].any()

    @property
    def state(self):
        return S(self.core.state)

    def running(self):
        assert self.send(Command.ARM) == CommandResult.ACCEPTED
        assert self.send(Command.RUN) == CommandResult.ACCEPTED
        assert self.state is S.RUNNING


@pytest.fixture()
def rig(config):
    r = Rig(config)
    assert r.state is S.BOOT
    r.tick()
    assert r.state is S.IDLE
    return r


def fresh_model(rig, g_n=None):
    dyn = np.zeros((), DYNAMICS)
    dyn["tick"] = rig.core.tick
    dyn["valid"] = 1
    dyn["m_kg"] = rig.core.m_kg
    dyn["g_n"] = rig.core.g_n if g_n is None else g_n
    return dyn


def test_boot_idle_armed_running_and_the_amplifiers(rig):
    assert not rig.core.enable
    assert rig.send(Command.RUN) == CommandResult.REFUSED          # not armed
    assert rig.send(Command.ARM) == CommandResult.ACCEPTED
    assert rig.state is S.ARMED and rig.core.enable
    assert rig.core.hold_l_m == pytest.approx(rig.l0)
    assert rig.send(Command.ARM) == CommandResult.REFUSED
    assert rig.send(Command.RUN) == CommandResult.ACCEPTED
    assert rig.state is S.RUNNING
    assert rig.core.telemetry["status"]["setpoint_tick"] == rig.tick_no - 1


def test_hold_command_and_back_to_running(rig):
    rig.running()
    assert rig.send(Command.HOLD) == CommandResult.ACCEPTED
    assert rig.state is S.HOLD
    assert rig.core.telemetry["setpoint"]["l_dot_d_mps"] == pytest.approx(np.zeros(6))
    assert rig.send(Command.RUN) == CommandResult.ACCEPTED
    assert rig.state is S.RUNNING


def test_fifo_underflow_holds_the_last_commanded_position(rig):
    rig.running()
    rig.sp["l_d_m"] = rig.l0 + 0.001
    rig.tick()
    rig.tick(sp=False)
    assert rig.state is S.HOLD
    assert rig.core.faults & Fault.FIFO_UNDERFLOW
    tel = rig.core.telemetry
    assert tel["setpoint"]["l_d_m"] == pytest.approx(rig.l0 + 0.001)       # no jump
    assert tel["setpoint"]["l_dot_d_mps"] == pytest.approx(np.zeros(6))
    assert tel["status"]["setpoint_tick"] == -1


def test_model_stale_is_flagged_and_too_old_holds(rig):
    rig.running()
    rig.tick(dyn=fresh_model(rig))
    assert rig.core.telemetry["status"]["model_age_ticks"] == 0
    rig.tick(rig.limits.stale_ticks + 1)
    assert rig.state is S.RUNNING and rig.core.faults & Fault.MODEL_STALE
    assert not rig.core.faults & Fault.MODEL_TOO_OLD
    rig.tick(rig.limits.max_age_ticks - rig.limits.stale_ticks)
    assert rig.state is S.HOLD and rig.core.faults & Fault.MODEL_TOO_OLD


def test_start_model_is_used_and_said(rig):
    rig.running()
    assert rig.core.telemetry["status"]["model_tick"] == -1


def test_pc_lost_holds_then_stops_at_rest(rig):
    rig.running()
    rig.tick(alive=False)
    assert rig.state is S.HOLD and rig.core.faults & Fault.PC_LOST
    rig.tick(rig.limits.pc_lost_stop_ticks, alive=False)
    assert rig.state is S.STOPPING
    rig.tick(rig.limits.rest_ticks, alive=False)
    assert rig.state is S.IDLE and not rig.core.enable


def test_stop_ends_at_rest_with_the_amplifiers_off(rig):
    rig.running()
    assert rig.send(Command.STOP) == CommandResult.ACCEPTED
    assert rig.state is S.STOPPING and rig.core.enable
    rig.tick(rig.limits.rest_ticks - 2)
    assert rig.state is S.STOPPING
    rig.tick(2)
    assert rig.state is S.IDLE and not rig.core.enable
    assert rig.core.force_n == pytest.approx(np.zeros(6))


def test_stop_that_never_comes_to_rest_times_out(rig):
    rig.running()
    rig.send(Command.STOP)
    rig.tick(rig.limits.stop_timeout_ticks - 2, rate_mps=0.01)
    assert rig.state is S.STOPPING
    rig.tick(2, rate_mps=0.01)
    assert rig.state is S.IDLE and not rig.core.enable


def test_soft_stroke_limit_stops_inside_the_limits(rig):
    rig.running()
    rig.fb["leg_length_m"][0] = rig.limits.stroke_hi_m + 1e-4
    rig.tick()
    assert rig.state is S.STOPPING and rig.core.faults & Fault.STROKE_LIMIT
    assert rig.core.hold_l_m[0] == pytest.approx(rig.limits.stroke_hi_m)


def test_setpoint_beyond_the_soft_limits_stops(rig):
    rig.running()
    rig.sp["l_d_m"][2] = rig.limits.stroke_lo_m - 1e-4
    rig.tick()
    assert rig.state is S.STOPPING and rig.core.faults & Fault.STROKE_LIMIT


def test_saturation_for_too_long_stops(rig):
    rig.running()
    dyn = fresh_model(rig, g_n=np.full(6, 5000.0))
    rig.tick(dyn=dyn)
    rig.tick(rig.limits.saturation_ticks - 2)
    assert rig.state is S.RUNNING
    assert rig.core.telemetry["u_request_n"].min() > 4000
    assert rig.core.telemetry["feedback"]["u_n"] == pytest.approx(np.full(6, 720.0))
    rig.tick()
    assert rig.state is S.STOPPING and rig.core.faults & Fault.SATURATION


@pytest.mark.parametrize("status, fault", [
    (Status.IO_ERROR, Fault.BOARD_IO), (Status.WATCHDOG, Fault.BOARD_WATCHDOG),
    (Status.AMPLIFIER, Fault.AMPLIFIER), (Status.ENCODER, Fault.ENCODER)])
def test_board_faults_cut_the_amplifiers(rig, status, fault):
    assert int(status) == int(fault)              # the supervisor relies on it
    rig.running()
    rig.tick(status=int(status))
    assert rig.state is S.FAULT and rig.core.faults == fault
    assert not rig.core.enable and rig.core.force_n == pytest.approx(np.zeros(6))


def test_a_watchdog_bite_in_idle_is_rearmed_not_latched(rig):
    rig.tick(status=int(Status.WATCHDOG))
    sup = rig.core.supervisor
    assert rig.state is S.IDLE and rig.core.faults == 0
    assert sup.idle_rearms == 1 and sup.reset_board


@pytest.mark.parametrize("status", [Status.IO_ERROR, Status.AMPLIFIER, Status.ENCODER,
                                    Status.WATCHDOG | Status.ENCODER])
def test_other_board_faults_in_idle_still_fault(rig, status):
    rig.tick(status=int(status))
    assert rig.state is S.FAULT and rig.core.faults == int(status)
    assert rig.core.supervisor.idle_rearms == 0


def test_missed_deadlines_in_idle_are_not_latched(rig):
    rig.tick(lateness_ns=(rig.limits.overrun_allowance + 5) * PERIOD_NS)
    assert rig.state is S.IDLE and rig.core.faults == 0


def test_emergency_stop_and_reset_from_fault(rig):
    rig.running()
    assert rig.send(Command.EMERGENCY_STOP) == CommandResult.ACCEPTED
    assert rig.state is S.FAULT and rig.core.faults & Fault.EMERGENCY_STOP
    assert not rig.core.enable
    assert rig.send(Command.ARM) == CommandResult.REFUSED
    assert rig.send(Command.STOP) == CommandResult.ACCEPTED
    assert rig.state is S.IDLE and rig.core.faults == 0
    assert rig.core.supervisor.reset_board


def test_internal_error_latches_and_faults(rig):
    rig.running()
    rig.core.step(None, None, None, rig.word, True, rig.t_ns)      # a bug's input
    assert rig.state is S.FAULT and rig.core.faults & Fault.INTERNAL
    assert not rig.core.enable
    rig.check_command()                   # off in the board command too, no force
    assert not rig.core.command["force_n"].any()


def test_overrun_beyond_the_allowance_is_latched(rig):
    rig.running()
    rig.tick(lateness_ns=(rig.limits.overrun_allowance + 0) * PERIOD_NS + 1)
    assert not rig.core.faults & Fault.OVERRUN
    rig.tick(lateness_ns=(rig.limits.overrun_allowance + 1) * PERIOD_NS)
    assert rig.core.faults & Fault.OVERRUN and rig.state is S.RUNNING


def test_arm_clears_the_last_runs_faults(rig):
    rig.running()
    rig.tick(sp=False)
    rig.send(Command.STOP)
    rig.tick(rig.limits.rest_ticks)
    assert rig.state is S.IDLE and rig.core.faults & Fault.FIFO_UNDERFLOW
    rig.send(Command.ARM)
    assert rig.core.faults == 0


def test_tick_allocates_nothing(rig):
    import tracemalloc

    rig.running()
    rig.tick(50, dyn=fresh_model(rig))
    tracemalloc.start()
    rig.tick(500)                   # numpy's and the interpreter's caches fill here, once
    first, _ = tracemalloc.get_traced_memory()
    rig.tick(5000)
    kept, _ = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert kept - first < 1024, kept - first
