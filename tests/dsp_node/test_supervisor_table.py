"""The supervisor's contract as tables: every command and every event from every state, each
limit at exactly its value and one tick beyond; then the parts of the shell and the tick the
supervisor relies on (the FIFO kept while not RUNNING, a pause between serve() calls, the
observer's clock standing still, a disabled drive's torque)."""

from __future__ import annotations

import numpy as np
import pytest

from dsp_node import _kernels as K
from dsp_node._estimator import TrackingObserver
from dsp_node._loop import ServoLoop
from dsp_node._supervisor import Supervisor, SupervisorLimits
from hal import Status as BoardStatus
from hal.sim._devices import Amplifiers
from shared.clock import VirtualClock
from shared.dpram import Command, CommandResult, Status
from shared.records import SETPOINT
from shared.servo_states import Fault, ServoState, fault_names
from tests.dsp_node.test_supervisor import PERIOD_NS, Rig

S = ServoState
A, R = CommandResult.ACCEPTED, CommandResult.REFUSED
ALL = list(S)
ACTIVE = (S.ARMED, S.RUNNING, S.HOLD, S.STOPPING)


def _sup(config, state):
    sup = Supervisor(SupervisorLimits(config.supervisor, config.machine, PERIOD_NS))
    sup.state = int(state)
    return sup


# ---- every command from every state ---------------------------------------------------------

COMMANDS = {   # command: {state: (answer, next state)}; a state not listed: REFUSED, unchanged
    Command.ARM: {S.IDLE: (A, S.ARMED)},
    Command.RUN: {S.ARMED: (A, S.RUNNING), S.HOLD: (A, S.RUNNING)},
    Command.HOLD: {S.ARMED: (A, S.HOLD), S.RUNNING: (A, S.HOLD), S.HOLD: (A, S.HOLD)},
    Command.STOP: {S.IDLE: (A, S.IDLE), S.ARMED: (A, S.STOPPING), S.RUNNING: (A, S.STOPPING),
                   S.HOLD: (A, S.STOPPING), S.STOPPING: (A, S.STOPPING),
                   S.FAULT: (A, S.IDLE)},
    Command.EMERGENCY_STOP: {s: (A, S.FAULT) for s in ALL},
}


@pytest.mark.parametrize("state", ALL)
@pytest.mark.parametrize("command", list(COMMANDS))
def test_every_command_from_every_state(config, command, state):
    sup = _sup(config, state)
    sup.faults = int(Fault.OVERRUN)
    answer, after = COMMANDS[command].get(state, (R, state))
    assert (sup.command(int(command)), S(sup.state)) == (answer, after)
    if command == Command.ARM and answer == A or state == S.FAULT and command == Command.STOP:
        assert sup.faults == 0                       # ARM and the reset clear the fault word
    elif command == Command.EMERGENCY_STOP:
        assert sup.faults & Fault.EMERGENCY_STOP
    if state == S.FAULT and command == Command.STOP:
        assert sup.reset_board


# ---- every event from every state (one check) -----------------------------------------------

_WATCHDOG = int(BoardStatus.WATCHDOG)
_ENCODER = int(BoardStatus.ENCODER)

EVENTS = {   # event: (check's arguments, {state: (next state, fault latched)})
    "encoder fault": (dict(board_status=_ENCODER),
                      {**{s: (S.FAULT, Fault.ENCODER) for s in (S.IDLE, *ACTIVE)},
                       S.FAULT: (S.FAULT, Fault.ENCODER)}),
    "watchdog bite": (dict(board_status=_WATCHDOG),
                      {S.IDLE: (S.IDLE, 0),
                       **{s: (S.FAULT, Fault.BOARD_WATCHDOG) for s in (*ACTIVE, S.FAULT)}}),
    "PC lost": (dict(pc_alive=False),
                {S.ARMED: (S.HOLD, Fault.PC_LOST), S.RUNNING: (S.HOLD, Fault.PC_LOST),
                 S.HOLD: (S.HOLD, Fault.PC_LOST)}),
    "no setpoint": (dict(has_setpoint=False), {S.RUNNING: (S.HOLD, Fault.FIFO_UNDERFLOW)}),
    "model too old": (dict(model_age="max+1"), {S.RUNNING: (S.HOLD, Fault.MODEL_TOO_OLD)}),
    "model stale": (dict(model_age="stale+1"), {S.RUNNING: (S.RUNNING, Fault.MODEL_STALE)}),
    "outside the stroke": (dict(outside_stroke=True),
                           {s: (S.STOPPING, Fault.STROKE_LIMIT) for s in ACTIVE}),
    "following error": (dict(motion=K.FERROR),
                        {s: (S.STOPPING, Fault.FOLLOWING_ERROR) for s in ACTIVE}),
    "DAC readback": (dict(motion=K.DAC_BAD), {s: (S.FAULT, Fault.DAC_READBACK) for s in ACTIVE}),
    "frozen counter": (dict(motion=K.FROZEN),
                       {s: (S.FAULT, Fault.ENCODER_FROZEN) for s in ACTIVE}),
    "force, no motion": (dict(motion=K.NO_MOTION),
                         {s: (S.FAULT, Fault.FORCE_NO_MOTION) for s in ACTIVE}),
    "a long gap": (dict(missed="allowance+1"), {s: (s, Fault.OVERRUN) for s in ACTIVE}),
}


def _check(sup, board_status=0, pc_alive=True, has_setpoint=True, model_age=0,
           outside_stroke=False, limited=False, rate=0.0, missed=0, ramping=False, motion=0):
    lim = sup.limits
    ages = {"max+1": lim.max_age_ticks + 1, "stale+1": lim.stale_ticks + 1}
    model_age = ages.get(model_age, model_age)
    missed = lim.overrun_allowance + 1 if missed == "allowance+1" else missed
    sup.check(board_status, pc_alive, has_setpoint, model_age, outside_stroke, limited, rate,
              missed, ramping, motion)


@pytest.mark.parametrize("state", [s for s in ALL if s != S.BOOT])
@pytest.mark.parametrize("event", list(EVENTS))
def test_every_event_from_every_state(config, event, state):
    args, table = EVENTS[event]
    sup = _sup(config, state)
    _check(sup, **args)
    after, fault = table.get(state, (state, 0))
    assert S(sup.state) == after, fault_names(sup.faults)
    assert sup.faults == int(fault), fault_names(sup.faults)


def test_boot_goes_idle_on_the_first_check_whatever_it_sees(config):
    for event, (args, _) in EVENTS.items():
        sup = _sup(config, S.BOOT)
        _check(sup, **args)
        assert S(sup.state) in (S.IDLE, S.FAULT), event
        assert S(sup.state) == S.IDLE or args.get("board_status") == _ENCODER, event


# ---- each limit exactly ------------------------------------------------------------------------

def _ticks_until(sup, state, n, **args):
    for k in range(1, n + 1):
        _check(sup, **args)
        if S(sup.state) != state:
            return k
    return None


@pytest.mark.parametrize("limit, state, args, after", [
    ("saturation_ticks", S.RUNNING, dict(limited=True), S.STOPPING),
    ("rest_ticks", S.STOPPING, dict(), S.IDLE),
    ("stop_timeout_ticks", S.STOPPING, dict(rate=1.0), S.IDLE),
])
def test_counted_limits_act_at_exactly_their_tick(config, limit, state, args, after):
    sup = _sup(config, state)
    n = getattr(sup.limits, limit)
    assert _ticks_until(sup, state, n + 5, **args) == n
    assert S(sup.state) == after


@pytest.mark.parametrize("state", [S.ARMED, S.RUNNING, S.HOLD])
def test_a_lost_pc_holds_then_stops_after_exactly_pc_lost_stop_ticks(config, state):
    sup = _sup(config, state)
    _check(sup, pc_alive=False)
    assert S(sup.state) == S.HOLD
    n = sup.limits.pc_lost_stop_ticks
    assert _ticks_until(sup, S.HOLD, n + 5, pc_alive=False) == n


def test_the_model_age_limits_are_exact(config):
    sup = _sup(config, S.RUNNING)
    lim = sup.limits
    _check(sup, model_age=lim.stale_ticks)
    assert sup.faults == 0
    _check(sup, model_age=lim.stale_ticks + 1)
    assert sup.faults == Fault.MODEL_STALE and S(sup.state) == S.RUNNING
    _check(sup, model_age=lim.max_age_ticks)
    assert S(sup.state) == S.RUNNING and not sup.faults & Fault.MODEL_TOO_OLD
    _check(sup, model_age=lim.max_age_ticks + 1)
    assert S(sup.state) == S.HOLD and sup.faults & Fault.MODEL_TOO_OLD


def test_the_overrun_allowance_is_exact(config):
    sup = _sup(config, S.RUNNING)
    _check(sup, missed=sup.limits.overrun_allowance)
    assert sup.faults == 0
    _check(sup, missed=sup.limits.overrun_allowance + 1)
    assert sup.faults == Fault.OVERRUN and S(sup.state) == S.RUNNING


# ---- on the servo tick: the amplifiers -------------------------------------------------------

@pytest.mark.parametrize("start", ["armed", "running"])
def test_a_pc_lost_while_armed_or_running_ends_with_the_amplifiers_off(config, start):
    rig = Rig(config)
    rig.tick()
    if start == "armed":
        assert rig.send(Command.ARM) == A and rig.state is S.ARMED
    else:
        rig.running()
    rig.tick(alive=False)
    assert rig.state is S.HOLD and rig.core.faults & Fault.PC_LOST and rig.core.enable
    lim = rig.limits
    rig.tick(lim.pc_lost_stop_ticks + lim.rest_ticks + 2, alive=False)
    assert rig.state is S.IDLE and not rig.core.enable and not rig.core.command["enable"]


# ---- the shell: what the supervisor relies on --------------------------------------------------


def test_the_fifo_is_kept_in_every_state_but_running(loop_rig):
    """The PC fills the FIFO ahead of RUN: ARMED and HOLD must not eat the pre-fill."""
    config, board, dsp, pc = loop_rig
    loop = ServoLoop(config, board, dsp, clock=VirtualClock(), liveness_ticks=1)
    pc.beat(0)
    loop.serve(3)                                          # IDLE
    entry = np.zeros((), SETPOINT)
    entry["l_d_m"] = loop.core.hold_l_m
    first = loop.core.tick + 3 + 5 + 5 + 1     # stamped for the ticks from the RUN on (the
    for k in range(10):                        # DSP refuses a setpoint for a tick it served)
        entry["tick"] = first + k
        assert pc.setpoints.push(entry) == Status.OK
    loop.serve(3)
    assert pc.setpoints.level() == 10                      # IDLE
    pc.post_command(Command.ARM)
    loop.serve(5)
    assert loop.core.state == ServoState.ARMED and pc.setpoints.level() == 10
    pc.post_command(Command.HOLD)
    loop.serve(5)
    assert loop.core.state == ServoState.HOLD and pc.setpoints.level() == 10
    pc.post_command(Command.RUN)
    loop.serve(3)
    assert loop.core.state == ServoState.RUNNING and pc.setpoints.level() == 7


def test_a_pause_between_serve_calls_is_not_counted_as_overruns(loop_rig):
    config, board, dsp, pc = loop_rig
    clock = VirtualClock()
    loop = ServoLoop(config, board, dsp, clock=clock, liveness_ticks=1)
    loop.serve(3)
    clock.advance(500 * PERIOD_NS)                         # the caller paused, not the loop
    loop.serve(3)
    assert loop.timing.overruns == 0 and loop.timing.ticks == 6


def test_an_observer_time_that_stands_still_is_one_period_not_a_reset():
    obs = TrackingObserver(80.0, PERIOD_NS)
    length = np.full(6, 0.5)
    obs.update(length, 0, None)
    for k in range(1, 20):                                 # moving at 0.1 m/s
        obs.update(length + 1e-4 * k, k * PERIOD_NS, None)
    moving = obs.rate_mps.copy()
    assert moving[0] > 0.05
    obs.update(length + 2e-3, 19 * PERIOD_NS, None)        # the same time again
    assert obs.rate_mps[0] > 0.5 * moving[0]               # not reset to rest


def test_a_disabled_drive_with_lag_has_no_torque_at_once():
    """Amplifiers off (FAULT, IDLE) means no force on the plant in the same substep, not the
    lag's decay from the last one."""
    amps = Amplifiers(72.0, 720.0, 0.002)
    amps.command(np.full(6, 5.0), 0b111111)
    for _ in range(20):
        amps.advance(1e-4)
    assert amps.force_n.min() > 100.0
    amps.command(np.full(6, 5.0), 0)
    assert not amps.force_n.any()
    amps.advance(1e-4)
    assert not amps.force_n.any()


def test_a_stale_model_is_kept_and_said_then_holds(config):
    """The model-age degrade: past model_stale_s the servo goes on RUNNING with the last model
    (its tick kept, the law's M, V, G unchanged) and says so (MODEL_STALE, a warning); past
    model_max_age_s it holds (MODEL_TOO_OLD)."""
    from tests.dsp_node.test_supervisor import fresh_model

    rig = Rig(config)
    rig.tick()
    rig.running()
    model = fresh_model(rig, g_n=np.full(6, 321.0))
    rig.tick(dyn=model)
    used = rig.core.model_tick
    lim = rig.limits
    rig.tick(lim.stale_ticks + 1)
    assert rig.state is S.RUNNING and rig.core.faults == Fault.MODEL_STALE
    assert Fault.MODEL_STALE & Fault.warnings()
    assert rig.core.model_tick == used and (rig.core.g_n == 321.0).all()
    rig.tick(lim.max_age_ticks - lim.stale_ticks - 1)
    assert rig.state is S.RUNNING and rig.core.telemetry["status"]["model_age_ticks"] == (
        lim.max_age_ticks)
    rig.tick()
    assert rig.state is S.HOLD and rig.core.faults & Fault.MODEL_TOO_OLD
