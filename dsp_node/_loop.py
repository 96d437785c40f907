"""The 1 ms loop shell around ServoCore: pacing, board I/O, the dual-port RAM, timing.

One tick: sleep to the absolute deadline (then spin its last part) -> board.read -> FIFO pop
(only when the servo consumes a setpoint) -> dynamics mailbox read -> ``core.step`` ->
board.write -> acknowledgement, feedback mailbox, telemetry ring, doorbell, heartbeat,
state and fault words. Nothing here allocates, imports, logs or raises per tick.

Overrun policy: a wake-up later than a whole period skips the deadlines it missed (they are
counted in ``timing.overruns``, never caught up with a burst of ticks); the next deadline is
the first one still ahead. The tick counter counts ticks served, one setpoint each, so a gap
delays the trajectory instead of jumping along it; the plant moves on during the gap (the old
command acting, as on the machine) and the board's watchdog switches the amplifiers off when
a gap outlasts it. With the amplifiers on (ARMED, RUNNING, HOLD, STOPPING) that bite is a
FAULT, and a wake-up that missed more than ``[supervisor] overrun_allowance`` deadlines
latches OVERRUN (a warning); in IDLE (amplifiers off, brakes on) both are only counted - the
overruns here, the bites in ``Supervisor.idle_rearms`` - and the board is re-armed.

Liveness: ``Dpram.peer_alive`` (a system call) is asked every ``liveness_ticks`` ticks, and
at once on a tick that brings a new command (a PC that arms right after attaching is alive).
"""

from __future__ import annotations

import os

import numpy as np

from dsp_node._servo import ServoCore
from dsp_node._supervisor import FAULT, IDLE
from dsp_node._timing import LoopTiming
from hal import Command as BoardCommand
from shared.clock import WallClock, seconds_to_ns, seconds_to_ticks
from shared.dpram import Command, Status
from shared.lifeline import launcher_gone
from shared.records import DYNAMICS, SETPOINT, TELEMETRY, field_word, record_words

_OK = Status.OK
_STOP = int(Command.STOP)
# The status words the shell writes into the core's telemetry (by index: a field read and
# write of the record costs ~0.7 us a tick).
_T_BSTAT, _T_EXEC = (field_word(TELEMETRY, "status", f) for f in ("board_status", "exec_ns"))


class ServoLoop:
    """The real-time shell. ``board``: ACTIVE; ``dpram``: the DSP side; ``clock``: a
    WallClock (or any clock of shared.clock). ``run(should_stop)`` serves ticks until
    ``should_stop()`` (asked every ``liveness_ticks``) or ``orphaned``, then brings the servo
    to a controlled stop and returns why it ended."""

    def __init__(self, config, board, dpram, core: ServoCore | None = None, clock=None,
                 liveness_ticks: int = 100, launcher_pid: int | None = None):
        self.config = config
        self.board, self.dpram = board, dpram
        self.core = core or ServoCore(config)
        self.clock = clock or WallClock()
        self.period_ns = config.dsp.period_ns
        self.liveness_ticks = int(liveness_ticks)
        self.timing = LoopTiming()
        self.orphan_ns = seconds_to_ns(config.supervisor.orphan_timeout_s)
        self._cmd = BoardCommand(self.core.command)    # the core writes it every tick
        self._tel_words = record_words(self.core.telemetry)
        self._sp = np.zeros((), SETPOINT)
        self._dyn = np.zeros((), DYNAMICS)
        # The launcher as it told its PID (dsp_command's --launcher-pid), read before any
        # reparenting; without one, the parent at construction (a shell's spm dsp).
        self._launcher = launcher_pid if launcher_pid is not None else os.getppid()
        self.pc_seen = False
        self.pc_lost_active = False     # the last PC vanished with the servo not in IDLE
        self.internal_errors = 0
        self._last_word = 0
        self._pc_alive = False
        self._alone_since_ns: int | None = None
        self._deadline_ns: int | None = None     # the last tick's deadline, kept across serve()
        self._next_deadline: int | None = None

    # ---- one tick ---------------------------------------------------------------------
    def tick(self, t_ns: int, lateness_ns: int) -> None:
        core, board, dp, period = self.core, self.board, self.dpram, self.period_ns
        fb = board.read(t_ns, period)
        word = dp.peer_command()
        if word != self._last_word:        # a command: ask now whether its PC is alive
            self._last_word = word
            self._check_peer(t_ns)
        sp = None
        if core.wants_setpoint(word) and dp.setpoints.pop(self._sp) == _OK:
            sp = self._sp
        dyn = self._dyn if dp.dynamics.read_new(self._dyn) == _OK else None
        core.step(fb.record, sp, dyn, word, self._pc_alive, t_ns, lateness_ns,
                  self.timing.overruns, dp.setpoints.level())
        status = board.write(self.clock.now_ns(), period, self._cmd)
        done_ns = self.clock.now_ns()
        if core.ack_word is not None:
            dp.acknowledge(core.ack_word, core.ack_result)
        tel, words = core.telemetry, self._tel_words
        words[_T_BSTAT] |= status
        words[_T_EXEC] = done_ns - t_ns
        if board.truth_valid:
            core.true_l_m[:] = board.truth_l_m
            core.true_pose_m_rad[:] = board.truth_pose_m_rad
        tel["truth_valid"] = board.truth_valid
        dp.feedback.write(core.feedback)
        dp.telemetry.write(tel)
        dp.bell.ring()
        dp.beat(done_ns)
        dp.set_state(core.state)
        dp.set_faults(core.faults)
        if core.supervisor.reset_board:        # FAULT -> IDLE, or a bite in IDLE: re-arm
            core.supervisor.reset_board = False
            self._reset_board(done_ns)
        self.timing.record(lateness_ns, done_ns - t_ns)

    def _internal_error(self) -> None:
        """The tick raised (the core catches its own; this is the shell's): FAULT with
        INTERNAL, and the amplifiers off by a write that needs nothing else to work."""
        self.internal_errors += 1
        self.core.fault_internal()       # no force, amplifiers off: in the board command too
        try:
            self.board.write(self.clock.now_ns(), self.period_ns, self._cmd)
            self.dpram.set_state(FAULT)
            self.dpram.set_faults(self.core.faults)
        except Exception:
            pass

    def _reset_board(self, t_ns: int) -> None:
        try:
            self.board.deactivate(t_ns)
            self.board.reset_faults(t_ns)
            self.board.activate()
        except Exception:                 # the next read shows what is still wrong
            pass

    # ---- the loop -----------------------------------------------------------------------
    def serve(self, n_ticks: int | None, should_stop=None) -> str:
        """Serve ticks (``n_ticks`` at most; None: no limit) until ``should_stop()`` or
        ``orphaned``; returns "stopped", "orphaned" or "ticks"."""
        period, now = self.period_ns, self.clock.now_ns()
        # Calls in a row (stop() serves one tick at a time) keep one schedule; a call after
        # a pause starts a new one instead of counting the pause as overruns.
        deadline = self._deadline_ns
        if deadline is None or now - deadline >= period:
            deadline = now
        try:
            return self._serve(n_ticks, should_stop, deadline)
        finally:
            self._deadline_ns = self._next_deadline

    def _serve(self, n_ticks, should_stop, deadline: int) -> str:
        clock, period, timing = self.clock, self.period_ns, self.timing
        served = 0
        while n_ticks is None or served < n_ticks:
            deadline += period
            lateness = clock.sleep_until_ns(deadline)
            if lateness >= period:             # skip what was missed; do not catch up
                missed = lateness // period
                timing.overruns += missed
                deadline += missed * period
            self._next_deadline = deadline
            try:
                self.tick(clock.now_ns(), lateness)
            except Exception:              # a bug of the shell's: latch it, amplifiers off
                self._internal_error()
            served += 1
            if served % self.liveness_ticks == 0:
                now = clock.now_ns()
                self._check_peer(now)
                if self.orphaned(now):
                    return "orphaned"
                if should_stop is not None and should_stop():
                    return "stopped"
        return "ticks"

    def _check_peer(self, now_ns: int) -> None:
        alive = self.dpram.peer_alive(now_ns)
        if self._pc_alive and not alive:
            # A PC that ends its run leaves the servo IDLE; one that dies mid-run does not.
            self.pc_lost_active = self.core.state != IDLE
        self._pc_alive = alive
        self.pc_seen |= alive
        if alive:
            self._alone_since_ns = None
            self.pc_lost_active = False
        elif self._alone_since_ns is None:
            self._alone_since_ns = now_ns

    def orphaned(self, now_ns: int) -> bool:
        """No PC for ``[supervisor] orphan_timeout_s``, and either the launcher has gone
        (it is no longer the parent) or the last PC died mid-run (it vanished with the servo
        not in IDLE): nobody will come. A PC that finished its run (the servo back in IDLE)
        leaves the DSP waiting for the next one while its launcher lives."""
        if self._alone_since_ns is None or now_ns - self._alone_since_ns < self.orphan_ns:
            return False
        return self.pc_lost_active or launcher_gone(self._launcher)

    def summary(self) -> str:
        """The lines ``spm dsp`` prints when it stops: the timing, and the watchdog bites
        in IDLE that were re-armed."""
        return (self.timing.summary() + f"\nboard watchdog: {self.core.supervisor.idle_rearms} "
                "bites in IDLE (re-armed, amplifiers were off)")

    def stop(self, timeout_s: float | None = None) -> bool:
        """A controlled stop: STOP to the supervisor, ticks served until the servo is IDLE
        (at rest, amplifiers off) or FAULT; True if it got there in ``timeout_s`` (default
        the stop timeout plus a second)."""
        sup = self.core.supervisor
        sup.command(_STOP)
        limit = timeout_s if timeout_s is not None else self.config.supervisor.stop_timeout_s + 1
        for _ in range(max(1, seconds_to_ticks(limit, self.period_ns))):
            if sup.state == IDLE or sup.state == FAULT:
                return True
            self.serve(1)
        return sup.state == IDLE or sup.state == FAULT
