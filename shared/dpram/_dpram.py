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
"""

from __future__ import annotations

import enum

from shared import records
from shared.clock import seconds_to_ns
from shared.dpram._doorbell import Doorbell
from shared.dpram._fifo import FifoConsumer, FifoProducer
from shared.dpram._map import COMMAND, FAULTS, HEARTBEAT, HEARTBEAT_NS, PID, STATE, Side
from shared.dpram._ring import RingReader, RingWriter
from shared.dpram._segment import SHM_DIR, Segment, pid_alive, side_words
from shared.dpram._seqlock import MailboxReader, MailboxWriter
from shared.errors import StartupError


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
    REFUSED = 2         # not allowed in the supervisor's present state


def pack_command(serial: int, command: int, result: int = 0) -> int:
    """The command word: ``serial << 16 | result << 8 | command`` (serial < 2^47)."""
    return (serial << 16) | ((result & 0xFF) << 8) | (command & 0xFF)


def unpack_command(word: int) -> tuple[int, Command, CommandResult]:
    """(serial, command, result) of a command word (not for the 1 ms path: compare words)."""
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
        self._peer = side_words(buf, m, Side(1 - side))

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
        own[HEARTBEAT] = own[HEARTBEAT] + 1

    def set_state(self, state: int) -> None:
        """Publish this side's state word (e.g. the supervisor state)."""
        self._own[STATE] = state

    def set_faults(self, faults: int) -> None:
        """Publish this side's fault word (a bit mask, 0 <= faults < 2^63)."""
        self._own[FAULTS] = faults

    def post_command(self, command: Command) -> int:
        """PC: post ``command`` for the DSP; returns its serial (the acknowledgement's)."""
        serial = (self._own[COMMAND] >> 16) + 1
        self._own[COMMAND] = pack_command(serial, command)
        return serial

    def acknowledge(self, word: int, result: CommandResult) -> None:
        """DSP: answer the command word ``word`` (as read from ``peer_command``)."""
        self._own[COMMAND] = (word & ~0xFF00) | ((result & 0xFF) << 8)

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
