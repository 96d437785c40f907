"""The 1 ms loop shell around ServoCore: pacing, board I/O, the dual-port RAM, timing.

One tick: sleep to the absolute deadline (then spin its last part) -> board.read -> FIFO pop
(only when the servo consumes a setpoint; after a gap, those of the deadlines missed too) ->
dynamics mailbox read -> ``core.step`` -> board.write -> acknowledgement, feedback mailbox,
telemetry ring, doorbell, heartbeat, state and fault words. Nothing here allocates, imports,
logs or raises per tick.

Overrun policy: a wake-up later than a whole period skips the deadlines it missed (they are
counted in ``timing.overruns``, never caught up with a burst of ticks); the next deadline is
the first one still ahead. The tick counter counts ticks served; RUNNING, the setpoints of
the missed deadlines are dropped (``ServoCore.setpoints_due``: the trajectory goes on where
time is, as the plant did); the plant moves on during the gap (the old
command acting, as on the machine) and the board's watchdog switches the amplifiers off when
a gap outlasts it. With the amplifiers on (ARMED, RUNNING, HOLD, STOPPING) that bite is a
FAULT, and a wake-up that missed more than ``[supervisor] overrun_allowance`` deadlines
latches OVERRUN (a warning); in IDLE (amplifiers off, brakes on) both are only counted - the
overruns here, the bites in ``Supervisor.idle_rearms`` - and the board is re-armed.

Host pauses (an emulated board only: a port that runs on the caller's time, not
``needs_wall_clock``, and ``[hal] pause_on_steal``): a tick more than ``_PAUSE_MIN_NS`` late
(its time, read after the wake-up, minus its deadline), or whose write comes that long after
its read (the host may take the CPU anywhere in the tick), asks how much of the gap the VM's
host stole from the loop's CPUs (``shared.host_steal``). That part, in whole periods, did not
pass for the emulated machine - its plant, watchdog and trajectory live in the DSP's process
and were frozen with it - so it is added to ``paused_ns``: the board's and the core's time run
that much behind the wall clock, and no setpoint is dropped for it. A stall without steal (the
DSP stopped, a slow tick of ours) is simulated as it was, the watchdog biting. The wall-clock
lateness is what ``timing`` records (the loop's own timing, beside the machine's floor) and
the telemetry's ``lateness_ns`` shows, with the paused part in ``host_paused_ns``.

Liveness: ``Dpram.peer_alive`` (a system call) is asked every ``liveness_ticks`` ticks, and
at once on a tick that brings a new command (a PC that arms right after attaching is alive).

Trust no word of the PC (``_peer``): every tick the PC's PID, heartbeat stamp, session and
FIFO level are range-checked, and the segment's magic; a new command word, every setpoint
popped and every new dynamics record before use; the PC's other words at each liveness
check. The per-tick part is compiled (``_kernels.intake``: the words as the last tick left
them, then the pops and the setpoint's checks, in one call; ``dynamics_check``); what is
new or wrong is looked at, and worded, in Python. A bad one
latches PEER_CORRUPT (a controlled stop where the amplifiers are on), the PC is not read
again, and ``serve`` returns "peer_corrupt". An exception of the shell's own
latches INTERNAL (a controlled stop; the traceback printed once, to stderr) and ``serve``
returns "internal"; one more (the stop's ticks fail too) switches the amplifiers off at once.

The hand-over between runs: a PC bumps its session word at attach; the tick that sees a new
session takes it over (``Dpram.take_session``: the FIFO emptied, the acknowledgement reset,
the mailbox's last read forgotten), and does the same when the PC is seen gone. A setpoint
stamped for a tick already served is refused and counted (``stale_setpoints``, and the DSP
side's ``stale`` word for the PC); a RUN whose first setpoint is farther than
``[supervisor] start_tolerance_m`` from a leg's measured length, or that asks a leg faster than
``start_speed_mps``, is REFUSED (``Refusal.START_DISTANCE``, ``START_SPEED``) and the FIFO
emptied.
"""

from __future__ import annotations

import os
import sys
import traceback

import numpy as np

from dsp_node import _kernels as _K
from dsp_node._kernels import TAKE_BAD as _TAKE_BAD
from dsp_node._kernels import TAKE_CORRUPT as _TAKE_CORRUPT
from dsp_node._kernels import TAKEN as _TAKEN
from dsp_node._kernels import intake as _intake
from dsp_node._kernels import take_setpoint as _take
from dsp_node._peer import PeerLimits
from dsp_node._servo import ServoCore
from dsp_node._supervisor import ACTIVE, FAULT, IDLE, STOPPING
from dsp_node._timing import LoopTiming
from hal import Command as BoardCommand
from shared.clock import WallClock, seconds_to_ns, seconds_to_ticks
from shared.dpram import MAGIC, PID_MAX, Command, Refusal, Side, Status, command_word_problem
from shared.dpram._map import COMMAND, HEARTBEAT_NS, PID, SESSION
from shared.host_steal import HOST_GAP_NS, StealMeter, describe_pauses
from shared.lifeline import launcher_gone
from shared.records import DYNAMICS, SETPOINT, TELEMETRY, field_offset, field_word, record_words
from shared.servo_states import Fault, ServoState, split_names

_OK = Status.OK
_LEVEL_BITS = _K.LEVEL_BITS
_LEVEL_MASK = (1 << _LEVEL_BITS) - 1
_RUNNING = int(ServoState.RUNNING)
_STOP, _RUN, _NONE = int(Command.STOP), int(Command.RUN), int(Command.NONE)
_F_PEER, _F_INTERNAL = int(Fault.PEER_CORRUPT), int(Fault.INTERNAL)
_WARNINGS = Fault.warnings()
_PC_STATE_MAX = 255             # the PC's state word: its own, not a servo state
# The status words the shell writes into the core's telemetry (by index: a field read and
# write of the record costs ~0.7 us a tick).
_T_BSTAT, _T_EXEC, _T_LATE, _T_PAUSE = (field_word(TELEMETRY, "status", f) for f in (
    "board_status", "exec_ns", "lateness_ns", "host_paused_ns"))
# A gap shorter than this is not asked about: /proc/stat counts steal in 10 ms ticks, so a
# shorter one cannot be told from a slow tick, and the watchdog rides through it anyway.
_PAUSE_MIN_NS = HOST_GAP_NS
_T_TRUTH = field_offset(TELEMETRY, "truth_valid")       # a byte
_copyto = np.copyto


class ServoLoop:
    """The real-time shell. ``board``: ACTIVE; ``dpram``: the DSP side; ``clock``: a
    WallClock (or any clock of shared.clock). ``run(should_stop)`` serves ticks until
    ``should_stop()`` (asked every ``liveness_ticks``) or ``orphaned``, or the first tick
    that latched PEER_CORRUPT or an INTERNAL error of the shell's, and returns why it ended;
    ``stop`` brings the servo to a controlled stop. ``corrupt``: what was found corrupt
    (None: nothing); ``stale_setpoints``: setpoints refused as stamped for a past tick, every
    session; ``refused_runs``: RUNs refused for their first setpoint's distance;
    ``host_pauses``, ``paused_ns``, ``longest_pause_ns``: the host pauses (see the module)
    and the emulated time they took; ``steal``: a ``StealMeter`` to use (None: one of the
    machine's where the board is emulated and ``[hal] pause_on_steal``, else none);
    ``faults_seen``: every fault bit latched in the loop's life (``fault_lines``);
    ``sessions``, ``faulted_sessions``: the PC sessions taken over, and those in which a
    fault (not a warning) was latched."""

    def __init__(self, config, board, dpram, core: ServoCore | None = None, clock=None,
                 liveness_ticks: int = 100, launcher_pid: int | None = None, steal=None):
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
        self._tel_bytes = self.core.telemetry.reshape(1).view(np.uint8)
        self._sp = np.zeros((), SETPOINT)
        self._dyn = np.zeros((), DYNAMICS)
        self._sp_words = record_words(self._sp)
        self.limits = PeerLimits(config, self.core.m_kg, self._sp, self._dyn)
        fifo = dpram.setpoints
        self._take_args = (fifo.seg, fifo.geometry, fifo.counters, self._sp_words)
        self._capacity, self._bounds = fifo.capacity, self.limits.bounds
        at = np.zeros(_K.A_N, np.int64)
        pc_side = dpram.segment.map.sides[Side.PC] // 8
        at[[_K.A_PID, _K.A_STAMP, _K.A_SESSION, _K.A_COMMAND, _K.A_MAGIC, _K.A_MAGIC_VALUE,
            _K.A_PID_MAX]] = (pc_side + PID, pc_side + HEARTBEAT_NS, pc_side + SESSION,
                              pc_side + COMMAND, 0, MAGIC, PID_MAX)
        self._seg, self._at, self._geo = fifo.seg, at, fifo.geometry
        self._fifo_counters = fifo.counters
        self._peer = dpram.peer
        self._magic = dpram.segment.buf[0:8].cast("Q")
        self._trusted = True
        self._session = 0               # the PC session taken over
        self._serial = 0                # the serial of the last command word seen
        self._word = 0                  # the command word the core was given last
        self.corrupt: str | None = None
        self.end: str | None = None     # "peer_corrupt" or "internal" once latched
        self.stale_setpoints = 0
        self._served = 0
        self._session_stale = 0
        self.refused_runs = 0
        # Every bit of the fault word over the loop's life (across serve() calls; the
        # supervisor clears the word at an ARM and a reset), and the sessions that faulted.
        self.faults_seen = 0
        self._faults_word = 0           # the word as the last tick left it
        self.sessions = 0               # PC sessions taken over
        self.faulted_sessions = 0       # ... in which a fault was latched (warnings aside)
        self._session_faulted = False
        # The launcher as it told its PID (dsp_command's --launcher-pid), read before any
        # reparenting; without one, the parent at construction (a shell's spm dsp).
        self._launcher = launcher_pid if launcher_pid is not None else os.getppid()
        self.pc_seen = False
        self.pc_lost_active = False     # the last PC vanished with the servo not in IDLE
        self.internal_errors = 0
        self._last_word = 0
        self._word_in = 0               # the newest command word to hand to the core
        self._pc_alive = False
        self._alone_since_ns: int | None = None
        self._deadline_ns: int | None = None     # the last tick's deadline, kept across serve()
        self._next_deadline: int | None = None
        # An emulated board: its port runs on the caller's t_ns (not needs_wall_clock).
        emulated = not getattr(getattr(board, "port", None), "needs_wall_clock", True)
        if (steal is None and emulated and config.hal.pause_on_steal
                and isinstance(self.clock, WallClock)):     # lock-step time has no host
            steal = StealMeter()
        self._steal = steal if steal is not None and steal.available else None
        self.host_pauses = 0
        self.paused_ns = 0              # emulated time behind the wall clock: the pauses' sum
        self.longest_pause_ns = 0
        # A pause found before a write delays the next wake-up by as much: that lateness is
        # the same stolen time (the meter has told it already), not to be simulated again.
        self._pause_carry_ns = 0

    # ---- one tick ---------------------------------------------------------------------
    def tick(self, t_ns: int, lateness_ns: int) -> None:
        """One tick at wall time ``t_ns``, ``lateness_ns`` after its deadline (wall); the
        board and the core see the emulated time, ``t_ns - self.paused_ns`` (host pauses:
        the module's docstring)."""
        core, board, dp, period = self.core, self.board, self.dpram, self.period_ns
        paused_ns = 0
        if lateness_ns >= _PAUSE_MIN_NS and self._steal is not None:
            paused_ns = self._host_pause(lateness_ns)
        offset = self.paused_ns
        late = max(lateness_ns - paused_ns - self._pause_carry_ns, 0)   # as the machine saw it
        self._pause_carry_ns = 0
        fb = board.read(t_ns - offset, period)
        sp = dyn = None
        level = 0
        if self._trusted:
            # One compiled look at the PC's words as the last tick left them, the FIFO's
            # level and the setpoint due (popped, checked); anything else (a new session or
            # command, a bad word) in Python.
            due = core.setpoints_due(self._word_in, late)
            code = _intake(self._seg, self._at, self._geo, self._fifo_counters,
                           self._sp_words, self._session, self._last_word, core.tick, due,
                           self._capacity, self._bounds)
            if code >= 0:
                level = code & _LEVEL_MASK
                if due:
                    sp = self._sp if code == level else self._taken(code >> _LEVEL_BITS,
                                                                    core.tick)
            else:
                level = self._words_moved(t_ns)
                if level >= 0:
                    if core.state != _RUNNING:      # a new command may change what is due
                        due = core.setpoints_due(self._word_in, late)
                    if due:
                        sp = self._take_setpoint(core.tick, due)
            if level >= 0:
                if self._word_in != self._word and self._trusted:
                    self._hand_over(sp, fb.record)
                if self._trusted and dp.dynamics.read_new(self._dyn) == _OK:
                    problem = self.limits.dynamics_problem(core.tick)
                    if problem:
                        self._corrupted(problem)
                    else:
                        dyn = self._dyn
            else:
                level = 0
            if not self._trusted:
                sp = dyn = None
        core.step(fb.record, sp, dyn, self._word, self._pc_alive, t_ns - offset, late,
                  self.timing.overruns, level)
        now = self.clock.now_ns()
        if now - t_ns >= _PAUSE_MIN_NS and self._steal is not None:
            # The host took the CPU between the read and the write: without this, the write
            # would come a whole steal after the last and bite the watchdog.
            inside = self._host_pause(now - t_ns)
            paused_ns += inside
            self._pause_carry_ns = inside
            offset = self.paused_ns
        status = board.write(now - offset, period, self._cmd)
        done_ns = self.clock.now_ns()
        if core.ack_word is not None:
            dp.acknowledge(core.ack_word, core.ack_result)
        tel, words = core.telemetry, self._tel_words
        words[_T_BSTAT] |= status
        words[_T_EXEC] = done_ns - t_ns
        words[_T_LATE] = lateness_ns
        words[_T_PAUSE] = paused_ns
        if board.truth_valid:
            _copyto(core.true_l_m, board.truth_l_m)     # no view made, as a[:] = b would
            _copyto(core.true_pose_m_rad, board.truth_pose_m_rad)
            self._tel_bytes[_T_TRUTH] = 1
        else:
            self._tel_bytes[_T_TRUTH] = 0                # tel["truth_valid"]: a field view a tick
        dp.feedback.write(core.feedback)
        dp.telemetry.write(tel)
        dp.bell.ring()
        dp.beat(done_ns)
        dp.set_state(core.state)
        dp.set_faults(core.faults)
        if core.faults != self._faults_word:
            self._faults_changed(core.faults)
        if core.supervisor.reset_board:        # FAULT -> IDLE, or a bite in IDLE: re-arm
            core.supervisor.reset_board = False
            self._reset_board(done_ns - offset)
        self.timing.record(lateness_ns, done_ns - t_ns)

    # ---- the PC's words ---------------------------------------------------------------
    def _words_moved(self, t_ns: int) -> int:
        """The PC's words are not as the last tick left them (``peer_scan``): a bad one is
        named and latched (-1: the PC is not read again), a new session taken over, a new
        command word taken; the FIFO's level (0..capacity), or -1 once corrupt."""
        w = self._peer
        if not (0 <= w[PID] <= PID_MAX and w[HEARTBEAT_NS] >= 0 and self._magic[0] == MAGIC):
            self._corrupted(self._words_problem())
            return -1
        if w[SESSION] != self._session:
            self._take_session(w[SESSION])
        word = w[COMMAND]
        if word != self._last_word and self._trusted:   # a command: is its PC alive?
            self._new_word(word, t_ns)
        level = self.dpram.setpoints.level()
        if level < 0:
            self._corrupted(f"FIFO head {level}: level out of 0..{self._capacity}")
        return level if self._trusted else -1

    def _words_problem(self) -> str:
        if self._magic[0] != MAGIC:
            return f"header magic {self._magic[0]:#018x}, expected {MAGIC:#018x}"
        return self.dpram.peer_problem(_PC_STATE_MAX) or "pc side: a word out of range"

    def _take_session(self, session: int) -> None:
        """A new PC (or a wild session word): take it over, nothing of the last one kept."""
        if not 0 <= session < 1 << 47 or session < self._session:
            self._corrupted(f"pc side: session {session}, expected {self._session}.."
                            f"{(1 << 47) - 1} (sessions only grow)")
            return
        self.sessions += 1
        self._session_faulted = False
        self._session = session
        self._session_stale = 0
        self.dpram.take_session(session)
        # The new PC's word (NONE at attach) is seen, not acted on; its next is a command.
        word = self._peer[COMMAND]
        if command_word_problem(word) is None and word >> 16 >= self._serial:
            self._last_word, self._serial = word, word >> 16

    def _new_word(self, word: int, t_ns: int) -> None:
        self._last_word = word
        problem = command_word_problem(word)
        if problem is None and word >> 16 < self._serial:
            problem = f"command serial {word >> 16}, expected >= {self._serial} (serials grow)"
        if problem is None and (word >> 8) & 0xFF:
            problem = f"command word {word:#x} with a result, expected none (the PC's)"
        if problem:
            self._corrupted("pc side: " + problem)
            return
        self._serial = word >> 16
        self._check_peer(t_ns)
        if word & 0xFF != _NONE:          # NONE: a PC's reset at attach or detach
            self._word_in = word

    def _take_setpoint(self, tick: int, due: int = 1):
        """The ``due``-th setpoint of the FIFO stamped for ``tick`` or later (those before are
        refused and counted; the ``due - 1`` before it are a gap's missed periods, dropped,
        ``ServoCore.setpoints_due``); None: not so many (EMPTY, TORN) or a corrupt one
        (latched). One compiled call (``_kernels.take_setpoint``: the pops and the checks)."""
        code = _take(*self._take_args, tick, due, self._capacity, self._bounds)
        return self._sp if code == 0 else self._taken(code, tick)

    def _taken(self, code: int, tick: int):
        """What ``take_setpoint`` said but "taken, none refused" (see _take_setpoint)."""
        refused, outcome = code >> 8, code & 0xFF
        if refused:
            self.stale_setpoints += refused
            self._session_stale += refused
            self.dpram.set_stale(self._session_stale)
        if outcome == _TAKEN:
            return self._sp
        if outcome == _TAKE_CORRUPT:
            self._corrupted(f"FIFO head out of 0..{self._capacity} ahead of its tail")
        elif outcome > _TAKE_BAD:
            self._corrupted(self.limits.setpoint_message(outcome - _TAKE_BAD, tick))
        return None

    def _hand_over(self, sp, fb) -> None:
        """A new command this tick (``_word_in``) for the core; a RUN only if its state
        refuses it anyway or its first setpoint ``sp`` is within start_tolerance_m of the
        legs of ``fb`` and asks no leg faster than start_speed_mps (a run starts from rest;
        else REFUSED here, START_DISTANCE or START_SPEED, and the FIFO emptied)."""
        word = self._word_in
        if (word & 0xFF == _RUN and sp is not None
                and self.core.state in (int(ServoState.ARMED), int(ServoState.HOLD))):
            lim = self.limits
            d = lim.start_distance_m(fb["leg_length_m"])
            v = lim.start_speed_mps()
            if d > lim.start_tolerance_m or v > lim.start_speed_max_mps:
                self.refused_runs += 1
                if d > lim.start_tolerance_m:
                    self.dpram.refuse(word, Refusal.START_DISTANCE, round(d * 1e6))
                else:
                    self.dpram.refuse(word, Refusal.START_SPEED, round(v * 1e6))
                self.dpram.setpoints.discard()
                self._word_in = self._word
                return
        self._word = word

    def _corrupted(self, what: str) -> None:
        """PEER_CORRUPT: latched (a controlled stop if the amplifiers are on), the PC not
        read again, ``serve`` ends; ``what`` is kept for the summary."""
        if self.corrupt is None:
            self.corrupt = what
        self._trusted = False
        self._pc_alive = False
        sup = self.core.supervisor
        sup.latch(_F_PEER, STOPPING if sup.state in ACTIVE else None)
        if self.end is None:
            self.end = "peer_corrupt"

    def _internal_error(self) -> None:
        """The tick raised (the core catches its own; this is the shell's). The first time:
        INTERNAL latched, its traceback printed once, a controlled stop where the amplifiers
        are on, ``serve`` ends. Again (the stop's ticks fail as well): FAULT, the amplifiers
        off by a write that needs nothing else to work."""
        self.internal_errors += 1
        sup = self.core.supervisor
        if self.internal_errors == 1:
            print("spm dsp: INTERNAL: the loop's tick raised (a bug); a controlled stop:\n"
                  + traceback.format_exc().rstrip(), file=sys.stderr, flush=True)
            sup.latch(_F_INTERNAL, STOPPING if sup.state in ACTIVE else None)
            if self.end is None:
                self.end = "internal"
            self._faults_changed(sup.faults)     # the raise skipped the tick's own look
            return
        self.core.fault_internal()       # no force, amplifiers off: in the board command too
        self._faults_changed(self.core.faults)
        try:
            self.board.write(self.clock.now_ns() - self.paused_ns, self.period_ns, self._cmd)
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
        ``orphaned``; returns "stopped", "orphaned", "ticks", or "peer_corrupt" /
        "internal" (from the tick that latched it on; ``stop`` then: see the class)."""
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
            scheduled = deadline
            lateness = clock.sleep_until_ns(deadline)
            t_ns = clock.now_ns()
            lateness = max(lateness, t_ns - scheduled)  # the host may take the CPU after
            if lateness >= period:             # the wake-up too; skip what was missed, do
                missed = lateness // period    # not catch up
                timing.overruns += missed
                deadline += missed * period
            self._next_deadline = deadline
            try:
                self.tick(t_ns, lateness)
            except Exception:              # a bug of the shell's: latch it, stop in control
                self._internal_error()
            served += 1
            self._served += 1
            if self.end is not None:
                return self.end
            # Counted over every call (lock-step and the stop serve one tick a call).
            if self._served % self.liveness_ticks == 0:
                now = clock.now_ns()
                self._check_peer(now)
                if self._steal is not None:    # a fresh baseline: a gap's steal is its own
                    self._steal.stolen_ns()
                if self.orphaned(now):
                    return "orphaned"
                if should_stop is not None and should_stop():
                    return "stopped"
        return "ticks"

    def _host_pause(self, gap_ns: int) -> int:
        """The part of a gap (``gap_ns``: a tick's lateness, or its read-to-write time) that
        the host stole: whole periods, at most ``gap_ns``; added to ``paused_ns``; 0 where
        the host stole nothing."""
        period = self.period_ns
        paused = min(self._steal.stolen_ns(), gap_ns) // period * period
        if paused > 0:
            self.host_pauses += 1
            self.paused_ns += paused
            self.longest_pause_ns = max(self.longest_pause_ns, paused)
        return paused

    def _check_peer(self, now_ns: int) -> None:
        if not self._trusted:
            return
        problem = self.dpram.peer_problem(_PC_STATE_MAX)
        if problem:
            self._corrupted(problem)
            return
        alive = self.dpram.peer_alive(now_ns)
        if self._pc_alive and not alive:
            # A PC that ends its run leaves the servo IDLE; one that dies mid-run does not.
            self.pc_lost_active = self.core.state != IDLE
            self.dpram.take_session(self._session)    # its FIFO, command and model: gone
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

    def _faults_changed(self, word: int) -> None:
        """The fault word moved (a tick latched or cleared bits): the bits that rose are
        kept for the life, and a fault's marks the session as one that faulted."""
        rising = word & ~self._faults_word
        self._faults_word = word
        self.faults_seen |= rising
        if rising & ~_WARNINGS and self._session and not self._session_faulted:
            self._session_faulted = True
            self.faulted_sessions += 1

    def fault_lines(self) -> list[str]:
        """The faults and, apart, the warnings latched at any time of the loop's life (the
        wording of ``spm run``'s summary; "none" when none), with the PC sessions in which a
        fault was latched."""
        faults, warnings = split_names(self.faults_seen | self.core.faults)
        where = f" (in {self.faulted_sessions} of {self.sessions} PC sessions)" if (
            faults and self.sessions) else ""
        return [f"faults: {', '.join(faults) + where if faults else 'none'}",
                "warnings" + (f" (latched, the servo went on): {', '.join(warnings)}"
                              if warnings else ": none")]

    def summary(self) -> str:
        """The lines ``spm dsp`` prints when it stops: the faults and warnings of its life,
        the timing, the watchdog bites in IDLE that were re-armed, the setpoints and RUNs
        refused, what was found corrupt."""
        lines = [*self.fault_lines(), self.timing.summary(),
                 f"board watchdog: {self.core.supervisor.idle_rearms} bites in IDLE "
                 "(re-armed, amplifiers were off)",
                 f"setpoints: {self.stale_setpoints} refused as stamped for a past tick; "
                 f"{self.refused_runs} RUNs refused (first setpoint beyond "
                 f"start_tolerance_m = {self.limits.start_tolerance_m:g} m)"]
        if self.steal_measured:
            lines.append(self.pause_line())
        if self.corrupt is not None:
            lines.append(f"PEER_CORRUPT: {self.corrupt}")
        return "\n".join(lines)

    @property
    def steal_measured(self) -> bool:
        """Whether host pauses are looked for (an emulated board, the wall clock, on)."""
        return self._steal is not None

    def pause_line(self) -> str:
        """The host pauses in one line (an emulated board whose steal is measured)."""
        return "host pauses: " + describe_pauses(self.host_pauses, self.paused_ns,
                                                 self.longest_pause_ns)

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
