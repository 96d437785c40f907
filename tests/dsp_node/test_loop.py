"""The loop shell with a real dual-port RAM and a PC side in the same process, on virtual
time: commands answered, setpoints consumed, feedback, telemetry and doorbell written, the
controlled stop, the overrun policy, a shell error latched instead of raised."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from dsp_node._loop import ServoLoop
from hal import Status as BoardStatus
from shared.clock import VirtualClock
from shared.config import load_config
from shared.dpram import Command, CommandResult, Status, unpack_command
from shared.records import SERVO_FEEDBACK, SETPOINT, TELEMETRY
from shared.servo_states import Fault, ServoState, fault_names
from tests.dsp_node.gaps import GapClock, ride

PERIOD_NS = 1_000_000


def _answer(pc, serial):
    got, _, result = unpack_command(pc.peer_command())
    return result if got == serial else None


def test_commands_setpoints_feedback_and_stop(loop_rig):
    config, board, dsp, pc = loop_rig
    loop = ServoLoop(config, board, dsp, clock=VirtualClock(), liveness_ticks=1)
    pc.beat(0)
    loop.serve(3)
    serial = pc.post_command(Command.ARM)
    loop.serve(2)
    assert _answer(pc, serial) == CommandResult.ACCEPTED
    assert pc.peer_state() == ServoState.ARMED
    l0 = loop.core.hold_l_m.copy()
    entry = np.zeros((), SETPOINT)
    entry["l_d_m"] = l0
    for k in range(10):
        entry["tick"] = 100 + k
        assert pc.setpoints.push(entry) == Status.OK
    serial = pc.post_command(Command.RUN)
    loop.serve(4)
    assert _answer(pc, serial) == CommandResult.ACCEPTED
    assert pc.peer_state() == ServoState.RUNNING
    assert pc.setpoints.level() == 6                   # one a tick from the RUN on
    fb = np.zeros((), SERVO_FEEDBACK)
    assert pc.bell.wait(0)
    assert pc.feedback.read(fb) == Status.OK and fb["tick"] == loop.core.tick - 1
    batch = np.zeros(64, TELEMETRY)
    n = pc.telemetry.drain(batch)
    assert n == loop.timing.ticks
    assert list(batch["setpoint"]["tick"][n - 4:n]) == [100, 101, 102, 103]
    # the loopback board is a velocity-mode drive: a force law never brings it to rest, so
    # the stop ends by its timeout, amplifiers off all the same
    assert loop.stop()
    assert loop.core.state == ServoState.IDLE and not loop.core.enable
    assert pc.peer_state() == ServoState.IDLE


def test_the_tick_adds_the_write_status_and_its_time_to_the_telemetry(loop_rig):
    """The board write's status bits go into the telemetry's board_status with the read's;
    exec_ns is the tick's time from its start to after the write."""
    config, board, dsp, pc = loop_rig
    clock = VirtualClock()
    loop = ServoLoop(config, board, dsp, clock=clock)
    board.deactivate(0)                # the read as before, the write refused: NOT_ACTIVE
    clock.advance(1234)
    loop.tick(0, 0)
    batch = np.zeros(4, TELEMETRY)
    assert pc.telemetry.drain(batch) == 1
    assert batch[0]["status"]["board_status"] == BoardStatus.NOT_ACTIVE
    assert batch[0]["status"]["exec_ns"] == 1234


def test_the_boards_truth_goes_into_the_telemetry_only_on_the_ticks_it_is_valid(loop_rig):
    config, board, dsp, pc = loop_rig
    loop = ServoLoop(config, board, dsp, clock=VirtualClock())
    read, truth = board.read, {"valid": True}

    def read_with_truth(t_ns, period_ns):        # as the sim board's read does
        fb = read(t_ns, period_ns)
        board.truth_valid = truth["valid"]
        board.truth_l_m[:] = np.arange(6) + 0.5
        board.truth_pose_m_rad[:] = -np.arange(6)
        return fb

    board.read = read_with_truth
    loop.tick(0, 0)
    truth["valid"] = False
    loop.tick(PERIOD_NS, 0)
    batch = np.zeros(4, TELEMETRY)
    assert pc.telemetry.drain(batch) == 2
    assert list(batch["truth_valid"][:2]) == [1, 0]
    assert np.array_equal(batch[0]["true_l_m"], np.arange(6) + 0.5)
    assert np.array_equal(batch[0]["true_pose_m_rad"], -np.arange(6))


def test_the_shells_tick_keeps_no_memory_running(loop_rig):
    """RUNNING with a setpoint popped and checked a tick and a new model every third: the
    shell's tick (the PC's words, the take, the publish) keeps nothing it allocates."""
    import tracemalloc

    from dsp_node import start_model
    from shared.records import DYNAMICS

    config, board, dsp, pc = loop_rig
    config = _wide_ferror(config)
    clock = VirtualClock()
    loop = _armed(config, board, dsp, pc, clock)
    entry = np.zeros((), SETPOINT)
    entry["l_d_m"] = loop.core.hold_l_m
    model = np.zeros((), DYNAMICS)
    model["m_kg"], model["v_n"], model["g_n"] = start_model(config)
    model["valid"] = 1

    def ticks(n):
        for k in range(n):
            level = pc.setpoints.level()
            entry["tick"] = loop.core.tick + level
            pc.setpoints.push(entry)
            if k % 3 == 0:
                model["tick"] = loop.core.tick
                pc.dynamics.write(model)
            pc.beat(clock.now_ns())
            loop.serve(1)

    ticks(2)
    pc.post_command(Command.RUN)
    ticks(300)
    assert loop.core.state == ServoState.RUNNING, fault_names(loop.core.faults)
    tracemalloc.start()
    ticks(300)                      # numpy's and the interpreter's caches fill here, once
    first, _ = tracemalloc.get_traced_memory()
    ticks(2000)
    kept, _ = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert loop.core.state == ServoState.RUNNING and loop.corrupt is None
    assert kept - first < 1024, kept - first


def test_missed_deadlines_are_skipped_and_counted(loop_rig):
    config, board, dsp, pc = loop_rig
    missed = config.supervisor.overrun_allowance + 1
    clock = GapClock(at=5, gap_ns=missed * PERIOD_NS + 10)
    loop = ServoLoop(config, board, dsp, clock=clock)
    loop.serve(10)
    assert loop.timing.overruns == missed, loop.corrupt
    assert loop.timing.ticks == 10                     # no burst of catch-up ticks
    assert clock.now_ns() == (10 + missed) * PERIOD_NS  # ten deadlines served, the rest skipped
    assert loop.core.faults == 0                       # IDLE: counted, not latched


def _armed(config, board, dsp, pc, clock) -> ServoLoop:
    loop = ServoLoop(config, board, dsp, clock=clock, liveness_ticks=1)
    pc.beat(0)
    loop.serve(3)
    pc.post_command(Command.ARM)
    loop.serve(2)
    assert loop.core.state == ServoState.ARMED, fault_names(loop.core.faults)
    return loop


def test_an_overrun_with_the_amplifiers_on_is_latched_as_a_warning(loop_rig):
    config, board, dsp, pc = loop_rig
    allowance = config.supervisor.overrun_allowance
    clock = GapClock(at=8, gap_ns=allowance * PERIOD_NS + 10)      # within the allowance
    loop = _armed(config, board, dsp, pc, clock)
    loop.serve(5)
    assert loop.timing.overruns == allowance and loop.core.faults == 0
    clock.at, clock.gap_ns = clock.n + 2, (allowance + 1) * PERIOD_NS
    pc.beat(clock.now_ns() + (allowance + 5) * PERIOD_NS)          # fresh after the gap
    loop.serve(5)
    assert loop.core.faults == Fault.OVERRUN and loop.core.state == ServoState.ARMED


def _wide_ferror(config):
    """The loopback board is a velocity-mode drive without physics: a force law does not
    track on it and its stop trips the following error; with the limit at its widest a life
    on it can be clean."""
    return dataclasses.replace(config, supervisor=dataclasses.replace(
        config.supervisor, ferror_m=1.0, min_ferror_m=1.0))


def _summary_lines(loop: ServoLoop) -> tuple[str, str]:
    lines = loop.summary().splitlines()
    faults = [x for x in lines if x.startswith("faults")]
    warnings = [x for x in lines if x.startswith("warnings")]
    assert len(faults) == len(warnings) == 1, lines
    return faults[0], warnings[0]


def test_the_summary_of_a_clean_life_says_none_on_both_lines(loop_rig):
    config, board, dsp, pc = loop_rig
    config = _wide_ferror(config)
    loop = _armed(config, board, dsp, pc, VirtualClock())
    assert loop.stop()
    assert _summary_lines(loop) == ("faults: none", "warnings: none")


def test_the_summary_lists_a_warning_apart_from_the_faults(loop_rig):
    config, board, dsp, pc = loop_rig
    config = _wide_ferror(config)
    allowance = config.supervisor.overrun_allowance
    clock = GapClock(at=8, gap_ns=(allowance + 1) * PERIOD_NS)
    loop = _armed(config, board, dsp, pc, clock)
    pc.beat(clock.now_ns() + (allowance + 10) * PERIOD_NS)         # fresh after the gap
    loop.serve(5)
    assert loop.core.faults == Fault.OVERRUN
    assert loop.stop()
    assert _summary_lines(loop) == (
        "faults: none", "warnings (latched, the servo went on): OVERRUN")


def test_the_summary_keeps_every_fault_of_the_life_after_the_word_is_cleared(loop_rig):
    """A fault latched in one PC session and cleared by the reset and the next ARM (the
    word the supervisor holds forgets it) is still in the summary, with the sessions in
    which one was latched; serve() calls in between change nothing."""
    config, board, dsp, pc = loop_rig
    config = _wide_ferror(config)
    clock = VirtualClock()
    loop = ServoLoop(config, board, dsp, clock=clock, liveness_ticks=1)
    for session in range(3):
        pc.open_session()
        pc.beat(clock.now_ns())
        loop.serve(2)
        assert loop.sessions == session + 1
        pc.post_command(Command.ARM)
        loop.serve(2)
        assert loop.core.state == ServoState.ARMED and loop.core.faults == 0
        if session == 1:
            pc.post_command(Command.EMERGENCY_STOP)
            loop.serve(2)
            assert loop.core.state == ServoState.FAULT
        pc.beat(clock.now_ns())
        pc.post_command(Command.STOP)                  # FAULT -> IDLE: the word reset
        loop.serve(2)
        assert loop.stop()
    assert loop.core.faults == 0
    assert _summary_lines(loop) == (
        "faults: EMERGENCY_STOP (in 1 of 3 PC sessions)", "warnings: none")


def test_a_watchdog_bite_in_idle_is_counted_and_the_board_rearmed(loop_rig):
    config, board, dsp, pc = loop_rig
    timeout_ns = round(config.hal.watchdog.timeout_s * 1e9)
    loop = ServoLoop(config, board, dsp, clock=GapClock(at=5, gap_ns=2 * timeout_ns))
    loop.serve(10)
    assert loop.core.supervisor.idle_rearms == 1
    assert loop.core.state == ServoState.IDLE and loop.core.faults == 0
    assert board.faults == 0 and not board.port._watchdog.bitten      # re-armed
    assert "1 bites in IDLE" in loop.summary()
    pc.beat(loop.clock.now_ns())
    serial = pc.post_command(Command.ARM)                              # the next PC may arm
    loop.serve(2)
    assert _answer(pc, serial) == CommandResult.ACCEPTED
    assert loop.core.state == ServoState.ARMED


def test_a_watchdog_bite_with_the_amplifiers_on_is_a_fault(loop_rig):
    config, board, dsp, pc = loop_rig
    timeout_ns = round(config.hal.watchdog.timeout_s * 1e9)
    clock = GapClock(at=8, gap_ns=timeout_ns + PERIOD_NS)
    loop = _armed(config, board, dsp, pc, clock)
    pc.beat(timeout_ns + 10 * PERIOD_NS)                               # the PC is not the cause
    loop.serve(3)
    assert loop.core.state == ServoState.FAULT
    assert loop.core.faults & Fault.BOARD_WATCHDOG and not loop.core.enable
    assert loop.core.supervisor.idle_rearms == 0
    serial = pc.post_command(Command.ARM)               # a FAULT refuses ARM ...
    loop.serve(2)
    assert _answer(pc, serial) == CommandResult.REFUSED
    serial = pc.post_command(Command.STOP)              # ... a PC clears it with STOP
    loop.serve(2)
    assert _answer(pc, serial) == CommandResult.ACCEPTED
    assert loop.core.state == ServoState.IDLE and loop.core.faults == 0 and board.faults == 0
    serial = pc.post_command(Command.ARM)
    loop.serve(2)
    assert _answer(pc, serial) == CommandResult.ACCEPTED
    assert loop.core.state == ServoState.ARMED


def test_a_shell_error_latches_internal_once_and_ends_the_loop(loop_rig, monkeypatch, capsys):
    """The shell's own exception: INTERNAL, its traceback once on stderr, a controlled stop
    (ARMED -> STOPPING), serve ends "internal"; the stop's ticks failing too switch the
    amplifiers off at once (FAULT), not an endless loop of errors."""
    config, board, dsp, pc = loop_rig
    loop = _armed(config, board, dsp, pc, VirtualClock())

    class Broken:
        def write(self, rec):
            raise RuntimeError("a bug in the shell")

    monkeypatch.setattr(dsp, "feedback", Broken())
    assert loop.serve(50) == "internal"
    assert loop.internal_errors == 1 and loop.timing.ticks == 5
    assert loop.core.state == ServoState.STOPPING and loop.core.faults & Fault.INTERNAL
    assert loop.stop(timeout_s=0.01)
    assert loop.core.state == ServoState.FAULT and not loop.core.enable
    err = capsys.readouterr().err
    assert err.count("Traceback") == 1 and "a bug in the shell" in err


def test_a_pc_that_arms_at_once_is_seen_alive(loop_rig):
    config, board, dsp, pc = loop_rig
    loop = ServoLoop(config, board, dsp, clock=VirtualClock(), liveness_ticks=100)
    loop.serve(2)                                      # no liveness check yet
    pc.beat(loop.clock.now_ns())
    serial = pc.post_command(Command.ARM)
    loop.serve(3)
    assert _answer(pc, serial) == CommandResult.ACCEPTED
    assert loop.core.state == ServoState.ARMED and not loop.core.faults & Fault.PC_LOST


def test_a_controlled_stop_keeps_the_loops_schedule(loop_rig):
    """stop() serves a tick at a time: each must wake on the same 1 ms grid as the ticks
    before it, not a period after the previous tick's work ended."""
    config, board, dsp, pc = loop_rig
    clock = VirtualClock()
    loop = ServoLoop(config, board, dsp, clock=clock)
    woke, tick = [], loop.tick

    def working_tick(t_ns, lateness_ns):
        woke.append(t_ns)
        tick(t_ns, lateness_ns)
        clock.advance(300_000)                         # the tick's own work: 0.3 ms
    loop.tick = working_tick
    pc.beat(0)
    loop.serve(3)
    pc.post_command(Command.ARM)
    loop.serve(2)
    assert loop.core.state == ServoState.ARMED, fault_names(loop.core.faults)
    loop.stop(timeout_s=0.01)                          # STOPPING: one serve(1) a tick
    assert len(woke) >= 10
    assert set(np.diff(woke).tolist()) == {PERIOD_NS}
    assert loop.timing.overruns == 0


# ---- host gaps on the simulated board in real time (tests/dsp_node/gaps.py) ----------------
def test_a_gap_while_running_shorter_than_the_watchdog_is_ridden_through():
    """40 ms at 18.75 mm/s with the last force held: the platform moves on by about v x gap
    (0.75 mm), the servo wakes up RUNNING on the setpoint for now (the missed ones dropped);
    OVERRUN says it happened."""
    r = ride(40, watchdog_s=0.05)
    assert r["state"] == ServoState.RUNNING, fault_names(r["faults"])
    assert r["faults"] == Fault.OVERRUN
    assert r["drift_m"] == pytest.approx(0.79e-3, abs=0.05e-3)     # measured 0.789 mm
    assert r["error_m"] < 0.4e-3                                   # measured 0.237 mm


def test_a_20_ms_stall_at_speed_is_caught_up_smoothly_and_warned():
    """The issue's case: a 20 ms stall at 0.18 m/s of the fastest leg (a 50 mm min-jerk move
    in 0.5 s, at its fastest point). The plant moved on through it: the setpoints of the
    missed deadlines are dropped, so the target is where the platform is in time, not 3.3 mm
    behind it (before: 156 N in one tick). Measured: 14 N, error 0.22 mm, RUNNING, OVERRUN."""
    r = ride(20, at_s=0.25, watchdog_s=1.0, move_s=0.5, z_m=0.05)
    assert r["state"] == ServoState.RUNNING, fault_names(r["faults"])
    assert r["faults"] == Fault.OVERRUN                      # a warning, not a fault
    assert r["du_n"] <= 150.0
    assert r["error_m"] < 0.5e-3


def test_a_gap_while_running_longer_than_the_watchdog_faults():
    r = ride(60, watchdog_s=0.05)
    assert r["state"] == ServoState.FAULT
    assert r["faults"] & Fault.BOARD_WATCHDOG and r["faults"] & Fault.OVERRUN


def test_a_gap_in_idle_longer_than_the_watchdog_does_not_latch():
    r = ride(60, at_s=None, watchdog_s=0.05)
    assert r["idle_rearms"] == 1 and r["board_faults"] == 0
    assert r["state"] == ServoState.RUNNING and r["faults"] == 0   # armed and ran afterwards


# ---- host pauses: the part of a gap the VM's host stole (steal time) -------------------------
def test_a_gap_the_host_stole_is_a_pause_of_the_emulated_machine():
    """The shared VM's 100 ms vCPU steals: with the whole gap stolen, the emulated machine
    was frozen with the DSP: no watchdog bite (50 ms), no setpoint dropped, no OVERRUN - the
    run is the one without the gap, to the bit; the pause counted and in the telemetry
    beside the wall lateness."""
    r = ride(100, stolen_ms=100, watchdog_s=0.05)
    assert r["state"] == ServoState.RUNNING, fault_names(r["faults"])
    assert r["faults"] == 0 and r["skipped"] == 0
    assert r["host_pauses"] == 1 and r["paused_ns"] == 100 * PERIOD_NS
    assert r["lateness_ns"] >= 100 * PERIOD_NS and r["host_paused_ns"] == 100 * PERIOD_NS
    calm = ride(0, watchdog_s=0.05)
    for key in ("drift_m", "error_m", "du_n", "track_du_n"):
        assert r[key] == calm[key], key


@pytest.mark.parametrize("in_tick", [1, 2], ids=["after-the-wake-up", "between-read-and-write"])
def test_a_steal_inside_the_tick_is_a_pause_too(in_tick):
    """The host can take the CPU after the wake-up, or between the board's read and write:
    the read or the write would come 100 ms after the last write and bite; the pause is
    found before it. Without steal it bites."""
    r = ride(100, stolen_ms=100, watchdog_s=0.05, in_tick=in_tick)
    assert r["state"] == ServoState.RUNNING, fault_names(r["faults"])
    assert r["host_pauses"] == 1 and r["paused_ns"] == 100 * PERIOD_NS
    assert r["host_paused_ns"] == 100 * PERIOD_NS and r["skipped"] == 0
    r = ride(100, stolen_ms=0, watchdog_s=0.05, in_tick=in_tick)
    assert r["state"] == ServoState.FAULT and r["faults"] & Fault.BOARD_WATCHDOG


@pytest.mark.parametrize("in_tick", [0, 1, 2])
def test_the_wake_up_after_a_pause_is_not_a_gap_again(in_tick):
    """Served as the product serves them (one call): a pause found inside a tick makes the
    next wake-up late by the same stolen time; that lateness is not simulated again (it was:
    99 setpoints dropped, the target 100 ms ahead of a plant that had not moved, then
    FOLLOWING_ERROR - 2 of 8 spm runs at load 3)."""
    r = ride(100, stolen_ms=100, watchdog_s=0.05, in_tick=in_tick, one_call=True)
    assert r["state"] == ServoState.RUNNING, fault_names(r["faults"])
    assert r["faults"] == 0 and r["skipped"] == 0 and r["paused_ns"] == 100 * PERIOD_NS
    r = ride(100, stolen_ms=0, watchdog_s=0.05, in_tick=in_tick, one_call=True)
    assert r["state"] == ServoState.FAULT and r["faults"] & Fault.BOARD_WATCHDOG


def test_a_gap_the_host_did_not_steal_bites_the_watchdog_as_before():
    """A stall of the DSP itself (SIGSTOP, a slow tick): no steal, simulated in full."""
    r = ride(100, stolen_ms=0, watchdog_s=0.05)
    assert r["state"] == ServoState.FAULT and r["faults"] & Fault.BOARD_WATCHDOG
    assert r["host_pauses"] == 0 and r["host_paused_ns"] == 0


def test_only_the_stolen_part_of_a_gap_pauses():
    """100 ms late, 30 ms of it stolen: the other 70 ms passed for the machine (> the 50 ms
    watchdog); 30 ms of a 40 ms gap leaves 10 ms, ridden through with the missed setpoints
    dropped as for any gap."""
    r = ride(100, stolen_ms=30, watchdog_s=0.05)
    assert r["state"] == ServoState.FAULT and r["faults"] & Fault.BOARD_WATCHDOG
    assert r["paused_ns"] == 30 * PERIOD_NS
    r = ride(40, stolen_ms=30, watchdog_s=0.05)
    assert r["state"] == ServoState.RUNNING, fault_names(r["faults"])
    assert r["paused_ns"] == 30 * PERIOD_NS and 9 <= r["skipped"] <= 11


def test_steal_beyond_the_gap_pauses_no_more_than_the_gap():
    """Steal of the other CPU (the meter sums the CPUs an unpinned loop may use) cannot make
    the machine pause longer than the loop was late."""
    r = ride(40, stolen_ms=200, watchdog_s=0.05)
    assert r["state"] == ServoState.RUNNING, fault_names(r["faults"])
    assert r["paused_ns"] == 40 * PERIOD_NS and r["skipped"] == 0


def test_a_real_board_and_lockstep_time_never_pause(loop_rig, monkeypatch):
    """No meter unless the port runs on the caller's time (not needs_wall_clock), the clock
    is the wall clock, and [hal] pause_on_steal."""
    from shared.clock import WallClock

    config, board, dsp, _ = loop_rig
    assert ServoLoop(config, board, dsp, clock=VirtualClock())._steal is None
    assert ServoLoop(config, board, dsp, clock=WallClock())._steal is not None
    off = load_config(overrides=[f'dpram.instance="{config.dpram.instance}"',
                                 "hal.pause_on_steal=false"])
    assert ServoLoop(off, board, dsp, clock=WallClock())._steal is None
    monkeypatch.setattr(type(board.port), "needs_wall_clock", True)
    assert ServoLoop(config, board, dsp, clock=WallClock())._steal is None


def _orphan_rig(loop_rig, arm: bool):
    config, board, dsp, pc = loop_rig
    config = load_config(overrides=[f'dpram.instance="{config.dpram.instance}"',
                                    "supervisor.orphan_timeout_s=0.05"])
    clock = VirtualClock()
    loop = ServoLoop(config, board, dsp, clock=clock, liveness_ticks=10)
    pc.beat(0)
    loop.serve(20)
    if arm:
        pc.post_command(Command.ARM)
        loop.serve(5)
        assert loop.core.state == ServoState.ARMED
    # The PC goes quiet: no beat after this; the heartbeat times out, then the orphan timeout.
    ticks = round((config.dpram.heartbeat_timeout_s + 0.2) * 1e9 / PERIOD_NS)
    return loop, loop.serve(ticks)


def test_a_pc_gone_from_idle_does_not_orphan_the_dsp(loop_rig):
    """Its run over, the servo IDLE: the launcher still lives, so the DSP waits for the
    next PC (five spm pc runs in a row against one spm dsp)."""
    loop, why = _orphan_rig(loop_rig, arm=False)
    assert why == "ticks" and loop.pc_seen and not loop.pc_lost_active


def test_a_pc_lost_mid_run_orphans_the_dsp(loop_rig):
    loop, why = _orphan_rig(loop_rig, arm=True)
    assert why == "orphaned" and loop.pc_lost_active
