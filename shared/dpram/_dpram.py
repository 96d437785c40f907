"""The dual-port RAM as one side sees it: its writers, its readers, its own words.

The PC and the DSP each open the same segment as their side; each gets the writer of the
blocks it owns and the reader of the others', so the one-writer-per-block rule holds by
construction::

    block        PC                   DSP
    setpoints    FifoProducer.push    FifoConsumer.pop
    dynamics     MailboxWriter.write  MailboxReader.read
    feedback     MailboxReader.read   MailboxWriter.write
    telemetry    RingReader.read      RingWriter.write
    bell         Doorbell.wait        Doorbell.ring
    own words    beat, set_state, set_faults, post_command / acknowledge

The command word is a single 8-byte word (no seqlock needed): ``serial << 16 | result << 8 |
command``. The PC posts ``(serial + 1, 0, command)``; the DSP, seeing a serial it has not
answered, acts and writes the same word with its result into its own command word.

The hand-over between runs: a PC at attach resets what it owns (FIFO, command word, model
mailbox) and bumps its ``session`` word; the DSP, seeing a session it has not taken, empties
the FIFO from its end, resets its acknowledgement, forgets the model mailbox's last read and
writes the session into its own ``session`` word; the PC uses the segment only after that
(``open_session``, ``take_session``). Nothing of an earlier run is then tracked. A PC at
detach resets the same again (``close_session``); the DSP does too when it sees the PC gone.

Every word read from the other side can be checked first (``peer_problem``): a process that
trusts a word of a corrupt segment (a PID beyond a C int, a level beyond the FIFO) raises or
misbehaves; one that checks can stop in control and say which word was wrong.
"""

from __future__ import annotations

import enum

from shared import records
from shared.clock import seconds_to_ns
from shared.dpram._doorbell import Doorbell
from shared.dpram._fifo import FifoConsumer, FifoProducer
from shared.dpram._map import (
    COMMAND,
    FAULTS,
    HEARTBEAT,
    HEARTBEAT_NS,
    PID,
    PID_MAX,
    REFUSAL,
    SESSION,
    SIDE_FIELDS,
    STALE,
    STATE,
    Side,
)
from shared.dpram._ring import RingReader, RingWriter
from shared.dpram._segment import SHM_DIR, Segment, pid_alive, side_words
from shared.dpram._seqlock import MailboxReader, MailboxWriter
from shared.errors import OperationError, StartupError


class Command(enum.IntEnum):
    """What the PC asks of the DSP's supervisor through the command word."""

    NONE = 0
    ARM = 1             # amplifiers on, holding position
    RUN = 2             # track the setpoint FIFO
    HOLD = 3            # controlled hold at the present position
    STOP = 4            # controlled stop, then amplifiers off
    EMERGENCY_STOP = 5  # amplifiers off now


class CommandResult(enum.IntEnum):
    """The DSP's answer in its acknowledgement."""

    PENDING = 0
    ACCEPTED = 1
    REFUSED = 2         # not allowed in the supervisor's present state (Refusal says why)


class Refusal(enum.IntEnum):
    """Why the DSP refused a command: the low byte of its ``refusal`` word, whose upper bits
    carry a value in micrometres where there is one (``value_um << 8 | reason``)."""

    NONE = 0
    STATE = 1           # not allowed in the supervisor's present state
    START_DISTANCE = 2  # RUN: the first setpoint is farther from the legs than
                        # [supervisor] start_tolerance_m (value: the largest leg's distance)
    PEER_CORRUPT = 3    # the DSP no longer trusts the segment
    START_SPEED = 4     # RUN: the first setpoint moves a leg faster than [supervisor]
                        # start_speed_mps (value: the fastest leg's speed, um/s)


_REFUSED = int(CommandResult.REFUSED)
_COMMANDS = frozenset(int(c) for c in Command)
_RESULTS = frozenset(int(r) for r in CommandResult)
_SESSION_MAX = 1 << 47


def command_word_problem(word: int) -> str | None:
    """What is wrong with a command word read from the segment (None: a word of ours)."""
    if word < 0:
        return f"command word {word}, expected >= 0"
    if word & 0xFF not in _COMMANDS:
        return f"command code {word & 0xFF}, expected one of {sorted(_COMMANDS)}"
    if (word >> 8) & 0xFF not in _RESULTS:
        return f"command result {(word >> 8) & 0xFF}, expected one of {sorted(_RESULTS)}"
    return None


def pack_command(serial: int, command: int, result: int = 0) -> int:
    """The command word: ``serial << 16 | result << 8 | command`` (serial < 2^47)."""
    return (serial << 16) | ((result & 0xFF) << 8) | (command & 0xFF)


def unpack_command(word: int) -> tuple[int, Command, CommandResult]:
    """(serial, command, result) of a command word (not for the 1 ms path: compare words);
    OperationError naming what is wrong for a word that is none of ours (a corrupt peer)."""
    problem = command_word_problem(word)
    if problem:
        raise OperationError(f"dual-port RAM: the peer's {problem} (a corrupt segment)")
    return word >> 16, Command(word & 0xFF), CommandResult((word >> 8) & 0xFF)


class Dpram:
    """One side's view of the segment ``spm-<instance>``; see the module docstring.

    ``create`` (normally the PC: it owns removal) or ``attach``; ``close`` when done (the
    creator's close removes the segment and the bell). Every hot-path method returns a
    status or a number and never raises.
    """

    def __init__(self, segment: Segment, read_retries: int, heartbeat_timeout_ns: int):
        self.segment = seg = segment
        self.heartbeat_timeout_ns = heartbeat_timeout_ns
        self.side = side = segment.side
        buf, m = seg.buf, seg.map
        pc = side is Side.PC
        crc = seg.checksum
        fifo = (buf, m.fifo_head, m.fifo_tail, m.fifo_slots, m.fifo_slot_bytes,
                m.fifo_capacity, records.SETPOINT, crc)
        ring = (buf, m.telemetry_count, m.telemetry_slots, m.telemetry_slot_bytes,
                m.telemetry_capacity, records.TELEMETRY, crc)
        self.setpoints = FifoProducer(*fifo) if pc else FifoConsumer(*fifo)
        if pc:
            self.dynamics = MailboxWriter(buf, m.dynamics, records.DYNAMICS, crc)
            self.feedback = MailboxReader(buf, m.feedback, records.SERVO_FEEDBACK, crc,
                                          read_retries)
            self.telemetry = RingReader(*ring, read_retries)
        else:
            self.dynamics = MailboxReader(buf, m.dynamics, records.DYNAMICS, crc,
                                          read_retries)
            self.feedback = MailboxWriter(buf, m.feedback, records.SERVO_FEEDBACK, crc)
            self.telemetry = RingWriter(*ring)
        try:
            self.bell = Doorbell(seg.bell_path)
        except OSError as e:
            raise StartupError(f"dual-port RAM {seg.path}: its doorbell {seg.bell_path}: "
                               f"{e.strerror}") from None
        self._own = side_words(buf, m, side)
        self.peer = side_words(buf, m, Side(1 - side))   # int64 words; shared.dpram._map index
        self._peer = self.peer
        self._beats = self._own[HEARTBEAT]
        self._session = self._own[SESSION]

    @classmethod
    def create(cls, cfg, side: Side = Side.PC, shm_dir: str = SHM_DIR) -> Dpram:
        """Create the segment of ``cfg`` (a config.dpram section) as ``side``; raises
        StartupError if a live instance holds the name (naming its PID)."""
        timeout_ns = seconds_to_ns(cfg.heartbeat_timeout_s)
        seg = Segment.create(cfg.instance, side, cfg.fifo_capacity, cfg.telemetry_capacity,
                             timeout_ns, cfg.checksum, shm_dir)
        return cls._open(seg, cfg.read_retries, timeout_ns)

    @classmethod
    def attach(cls, cfg, side: Side = Side.DSP, shm_dir: str = SHM_DIR) -> Dpram:
        """Attach to the segment of ``cfg`` as ``side`` (never removes it); raises
        StartupError if it is missing, refused (header) or stale, or the side is taken."""
        timeout_ns = seconds_to_ns(cfg.heartbeat_timeout_s)
        seg = Segment.attach(cfg.instance, side, timeout_ns, shm_dir)
        return cls._open(seg, cfg.read_retries, timeout_ns)

    @classmethod
    def _open(cls, seg: Segment, read_retries: int, timeout_ns: int) -> Dpram:
        try:
            return cls(seg, read_retries, timeout_ns)
        except BaseException:
            seg.close()
            raise

    # ---- this side's own words -------------------------------------------------------------
    def beat(self, now_ns: int) -> None:
        """The heartbeat: count one and stamp ``now_ns`` (CLOCK_MONOTONIC, ns)."""
        own = self._own
        own[HEARTBEAT_NS] = now_ns
        self._beats = beats = (self._beats + 1) & 0x7FFF_FFFF_FFFF_FFFF   # never overflows
        own[HEARTBEAT] = beats

    def set_state(self, state: int) -> None:
        """Publish this side's state word (e.g. the supervisor state)."""
        self._own[STATE] = state

    def set_faults(self, faults: int) -> None:
        """Publish this side's fault word (a bit mask, 0 <= faults < 2^63)."""
        self._own[FAULTS] = faults

    def post_command(self, command: Command) -> int:
        """PC: post ``command`` for the DSP; returns its serial (the acknowledgement's)."""
        serial = ((self._own[COMMAND] >> 16) + 1) % _SESSION_MAX
        self._own[COMMAND] = pack_command(serial, command)
        return serial

    def acknowledge(self, word: int, result: CommandResult) -> None:
        """DSP: answer the command word ``word`` (as read from ``peer_command``); a REFUSED
        one as not allowed in the present state (``refuse`` says another reason)."""
        if result == _REFUSED:
            self._own[REFUSAL] = int(Refusal.STATE)
        self._own[COMMAND] = (word & ~0xFF00) | ((result & 0xFF) << 8)

    def refuse(self, word: int, reason: Refusal, value_um: int = 0) -> None:
        """DSP: answer ``word`` REFUSED, saying why in the ``refusal`` word (written first,
        so that the PC reads the reason of this refusal once it sees the answer)."""
        self._own[REFUSAL] = (max(0, min(int(value_um), 1 << 40)) << 8) | int(reason)
        self._own[COMMAND] = (word & ~0xFF00) | (_REFUSED << 8)

    def set_stale(self, count: int) -> None:
        """DSP: setpoints of this session refused as stamped for a past tick."""
        self._own[STALE] = count

    # ---- the hand-over between runs ------------------------------------------------------------
    def open_session(self) -> int:
        """PC, at attach: reset the command word (NONE, its serial kept: the next command's
        serial is above every one the DSP has answered) and the model mailbox (nothing of an
        earlier PC's stays readable), then bump the session; returns the new session number.
        The DSP empties the FIFO when it takes the session: use the segment only once
        ``session_taken()``."""
        self._reset_pc_words()
        own = self._own
        self._session = session = (max(own[SESSION], self._peer[SESSION], 0) + 1) \
            % _SESSION_MAX or 1
        own[SESSION] = session
        return session

    def session_taken(self) -> bool:
        """PC: the DSP has taken this PC's session over (FIFO emptied at its end, its
        acknowledgement reset)."""
        return self._session > 0 and self._peer[SESSION] == self._session

    def close_session(self) -> None:
        """PC, at detach: reset the command word and the model mailbox again (the DSP empties
        the FIFO when it sees this side gone)."""
        self._reset_pc_words()

    def _reset_pc_words(self) -> None:
        own = self._own
        serial = max(own[COMMAND] >> 16, self._peer[COMMAND] >> 16, 0) % _SESSION_MAX
        own[COMMAND] = pack_command(serial, Command.NONE)
        self.dynamics.reset()

    def peer_refusal_reason(self) -> int:
        """PC: the ``Refusal`` code of the last command the DSP refused (an int: the word
        is the peer's, not trusted to be one of ours)."""
        return self._peer[REFUSAL] & 0xFF

    def peer_refusal(self) -> str:
        """PC: why the DSP refused the last command it refused, in words."""
        word = self._peer[REFUSAL]
        reason, value_um = word & 0xFF, word >> 8
        if reason == Refusal.START_DISTANCE:
            return (f"its first setpoint is {value_um / 1000:.3f} mm from a leg's measured "
                    f"length, beyond [supervisor] start_tolerance_m")
        if reason == Refusal.START_SPEED:
            return (f"its first setpoint moves a leg at {value_um / 1000:.3f} mm/s, beyond "
                    "[supervisor] start_speed_mps (a run starts from rest)")
        if reason == Refusal.PEER_CORRUPT:
            return "the DSP no longer trusts the segment (PEER_CORRUPT)"
        return "not allowed in its present state"

    def peer_session(self) -> int:
        """The peer's session word (DSP: compare with the one taken; a new one: take it)."""
        return self._peer[SESSION]

    def take_session(self, session: int) -> int:
        """DSP: take session ``session`` over (or, with the PC's own, clean up after it):
        the FIFO emptied from this end, the acknowledgement, refusal and stale words reset,
        the model mailbox's last read forgotten. Returns the setpoints dropped."""
        dropped = self.setpoints.discard()
        self.dynamics.reset()
        own = self._own
        own[COMMAND] = own[REFUSAL] = own[STALE] = 0
        own[SESSION] = session
        return max(0, dropped)

    def peer_problem(self, max_state: int) -> str | None:
        """What makes a word of the peer's side out of range, or None: the PID (0 or
        1..PID_MAX), counters, stamps and words that cannot be negative, the state
        (0..max_state), the command word (a known code and result). (A stamp from the
        future is not checked: the lock-step harness and the tests stamp virtual time
        beside the attach's real one; a dead peer's PID keeps it dead whatever its stamp.)"""
        w = self._peer
        name = Side(1 - self.side).name.lower()
        values = dict(zip(SIDE_FIELDS, w.tolist()))
        if not 0 <= values["pid"] <= PID_MAX:
            return f"{name} side: pid {values['pid']}, expected 0..{PID_MAX}"
        for key in ("heartbeat", "heartbeat_ns", "faults", "session", "refusal", "stale"):
            if values[key] < 0:
                return f"{name} side: {key} {values[key]}, expected >= 0"
        if not 0 <= values["state"] <= max_state:
            return f"{name} side: state {values['state']}, expected 0..{max_state}"
        problem = command_word_problem(values["command"])
        return f"{name} side: {problem}" if problem else None

    # ---- the peer's words --------------------------------------------------------------------
    def peer_command(self) -> int:
        """The peer's command word: the PC's command (DSP side) or the DSP's acknowledgement
        (PC side); compare it with the last one seen, ``unpack_command`` when it changed."""
        return self._peer[COMMAND]

    def peer_state(self) -> int:
        return self._peer[STATE]

    def peer_faults(self) -> int:
        return self._peer[FAULTS]

    def peer_heartbeat(self) -> int:
        """Heartbeats the peer has counted (moving: the peer is working)."""
        return self._peer[HEARTBEAT]

    def peer_alive(self, now_ns: int) -> bool:
        """Whether the peer is attached, its process exists and it beat within the timeout.
        Not for every tick: it makes a system call (kill(pid, 0)), and only when the heartbeat
        is fresh. (The peer's words are held since the attach; no message is built.)"""
        peer = self._peer
        pid = peer[PID]
        return (pid != 0 and now_ns - peer[HEARTBEAT_NS] <= self.heartbeat_timeout_ns
                and pid_alive(pid))

    def close(self) -> None:
        """Leave the segment (the creator removes it and its bell). Safe to call twice. The
        blocks' views are kept, so that a call after close still never raises (it lands in
        the old mapping, which a peer still attached may read: do not use a closed side);
        the mapping goes with this object."""
        self.bell.close()
        self.segment.close()

    def __enter__(self) -> Dpram:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
