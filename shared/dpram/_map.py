"""The segment's map: where every block sits, built from the per-tick records, and its header.

The map is fixed by two capacities (FIFO entries, telemetry records) and the record sizes of
``shared.records``; every block starts on a 64-byte line so that the two sides' words never
share a cache line. The header (the first line and the next) says what the segment is, for a
peer to check before it reads anything else::

    offset  block           writer  layout
    0       header          creator HEADER (static; header_crc32 over everything before it)
    192     pc side         PC      SIDE words: pid, heartbeat, heartbeat_ns, state, faults,
                                    command, session, refusal, stale
    320     dsp side        DSP     SIDE words (command = the acknowledgement)
    448     dynamics        PC      seqlock block: seq, crc32, records.DYNAMICS
    ...     feedback        DSP     seqlock block: seq, crc32, records.SERVO_FEEDBACK
    ...     fifo head       PC      u64: entries pushed so far
    ...     fifo tail       DSP     u64: entries popped so far
    ...     fifo slots      PC      fifo_capacity x (crc32, records.SETPOINT)
    ...     telemetry count DSP     u64: records written so far
    ...     telemetry slots DSP     telemetry_capacity x (seq, crc32, records.TELEMETRY)

``segment_map(fifo_capacity, telemetry_capacity)`` gives the offsets; docs/dual-port-ram.md
explains each protocol.
"""

from __future__ import annotations

import enum
import zlib
from dataclasses import dataclass

import numpy as np

from shared import records

MAGIC = int.from_bytes(b"SPMDPRAM", "little")
# Changes whenever the map below changes; records.LAYOUT_VERSION covers the records.
MAP_VERSION = 2
LINE = 64
CONTROL_BYTES = 16          # a seqlock block's two words: seq, crc32
FIFO_CONTROL_BYTES = 8      # a FIFO slot's one word: crc32

# Written once by the creator before the magic; read by every peer before anything else.
HEADER = np.dtype([
    ("magic", np.uint64),                    # b"SPMDPRAM", little-endian
    ("map_version", np.uint32),              # MAP_VERSION of the creator
    ("records_version", np.uint32),          # records.LAYOUT_VERSION of the creator
    ("flags", np.uint32),                    # FLAG_CRC32: payloads carry their crc32
    ("header_bytes", np.uint64),             # offset of the first block after the sides
    ("segment_bytes", np.uint64),            # size of the whole segment
    ("fifo_capacity", np.uint64),            # setpoint FIFO slots (power of two)
    ("telemetry_capacity", np.uint64),       # telemetry ring slots (power of two)
    ("setpoint_bytes", np.uint32),           # records.SETPOINT.itemsize of the creator
    ("dynamics_bytes", np.uint32),           # records.DYNAMICS.itemsize
    ("feedback_bytes", np.uint32),           # records.SERVO_FEEDBACK.itemsize
    ("telemetry_bytes", np.uint32),          # records.TELEMETRY.itemsize
    ("creator_pid", np.int64),               # the process that owns removal
    ("created_ns", np.int64),                # CLOCK_MONOTONIC at creation
    ("instance", "S48"),                     # the instance name (the segment is spm-<instance>)
    ("header_crc32", np.uint32),             # zlib.crc32 of every header byte before this field
], align=True)
HEADER_CRC_OFFSET = HEADER.fields["header_crc32"][1]
FLAG_CRC32 = 1
# Where stores are seen in program order and loads are not reordered (x86-64's TSO), the
# sequence counters alone make a torn read detectable; elsewhere the crc32 is the guard.
TSO_MACHINES = ("x86_64", "amd64", "i386", "i686", "x86")


def resolve_checksum(choice: str, machine: str) -> bool:
    """Whether payloads carry a crc32: ``choice`` is 'on', 'off' or 'auto' (on unless
    ``machine``, as platform.machine() names it, is an x86)."""
    if choice == "auto":
        return machine.lower() not in TSO_MACHINES
    return choice == "on"


# Each side's words, written only by that side (single aligned 8-byte stores: no seqlock):
#   pid             the process holding the side (0: none; 1..PID_MAX)
#   heartbeat       beats counted (>= 0)
#   heartbeat_ns    CLOCK_MONOTONIC of the last beat (ns)
#   state           the side's state word (the DSP's: shared.servo_states.ServoState)
#   faults          the side's fault word (a bit mask >= 0)
#   command         PC: the command posted; DSP: its acknowledgement (shared.dpram.Command)
#   session         PC: the number of its attach, bumped by each PC at attach (>= 1; 0: none
#                   yet); DSP: the session it has taken over (FIFO emptied, command word and
#                   model mailbox reset for it): the PC uses the segment only once they match
#   refusal         DSP: why its last REFUSED was refused, ``value_um << 8 | Refusal`` (0: PC)
#   stale           DSP: setpoints of this session refused as stamped for a past tick (0: PC)
SIDE_FIELDS = ("pid", "heartbeat", "heartbeat_ns", "state", "faults", "command", "session",
               "refusal", "stale")
SIDE = np.dtype([(name, np.int64) for name in SIDE_FIELDS], align=True)
PID, HEARTBEAT, HEARTBEAT_NS, STATE, FAULTS, COMMAND, SESSION, REFUSAL, STALE = range(
    len(SIDE_FIELDS))
# The largest PID a word may hold: Linux's PID_MAX_LIMIT (2^22; /proc/sys/kernel/pid_max is
# at most this). A larger one is not a process: a corrupt word.
PID_MAX = 1 << 22


class Side(enum.IntEnum):
    """The two ends of the DPRAM; the value is the side's index in the map."""

    PC = 0
    DSP = 1


def _up(n: int, to: int = LINE) -> int:
    return -(-n // to) * to


@dataclass(frozen=True)
class SegmentMap:
    """Byte offsets of every block of a segment with these capacities (all multiples of 64)."""

    fifo_capacity: int
    telemetry_capacity: int
    sides: tuple[int, int]
    header_bytes: int
    dynamics: int
    feedback: int
    fifo_head: int
    fifo_tail: int
    fifo_slots: int
    fifo_slot_bytes: int
    telemetry_count: int
    telemetry_slots: int
    telemetry_slot_bytes: int
    segment_bytes: int


def segment_map(fifo_capacity: int, telemetry_capacity: int) -> SegmentMap:
    """The map for these capacities (powers of two, checked by the config and the header)."""
    at = _up(HEADER.itemsize)
    sides = (at, at + _up(SIDE.itemsize))
    at = header_bytes = sides[1] + _up(SIDE.itemsize)
    dynamics, at = at, at + _up(CONTROL_BYTES + records.DYNAMICS.itemsize)
    feedback, at = at, at + _up(CONTROL_BYTES + records.SERVO_FEEDBACK.itemsize)
    fifo_head, fifo_tail, at = at, at + LINE, at + 2 * LINE
    fifo_slot_bytes = _up(FIFO_CONTROL_BYTES + records.SETPOINT.itemsize, 8)
    fifo_slots, at = at, _up(at + fifo_capacity * fifo_slot_bytes)
    telemetry_count, at = at, at + LINE
    telemetry_slot_bytes = _up(CONTROL_BYTES + records.TELEMETRY.itemsize, 8)
    telemetry_slots = at
    at = _up(at + telemetry_capacity * telemetry_slot_bytes)
    return SegmentMap(fifo_capacity, telemetry_capacity, sides, header_bytes, dynamics,
                      feedback, fifo_head, fifo_tail, fifo_slots, fifo_slot_bytes,
                      telemetry_count, telemetry_slots, telemetry_slot_bytes, at)


def header_map(h: np.void) -> SegmentMap:
    """The map of the capacities a header ``h`` (from ``read_header``) records."""
    return segment_map(int(h["fifo_capacity"]), int(h["telemetry_capacity"]))


def read_header(buf) -> np.void:
    """A copy of the header at the start of ``buf`` (no view into the segment survives)."""
    return np.frombuffer(bytes(buf[:HEADER.itemsize]), HEADER, count=1)[0]


def header_crc(buf) -> int:
    """crc32 of the header's bytes before its checksum field (``buf``: the segment's bytes)."""
    return zlib.crc32(buf[:HEADER_CRC_OFFSET])


def new_header(m: SegmentMap, instance: str, creator_pid: int, created_ns: int,
               flags: int) -> np.ndarray:
    """The header of a segment with map ``m``, checksum set (magic last, by the caller)."""
    h = np.zeros((), HEADER)
    h["flags"] = flags
    h["magic"] = MAGIC
    h["map_version"], h["records_version"] = MAP_VERSION, records.LAYOUT_VERSION
    h["header_bytes"], h["segment_bytes"] = m.header_bytes, m.segment_bytes
    h["fifo_capacity"], h["telemetry_capacity"] = m.fifo_capacity, m.telemetry_capacity
    h["setpoint_bytes"] = records.SETPOINT.itemsize
    h["dynamics_bytes"] = records.DYNAMICS.itemsize
    h["feedback_bytes"] = records.SERVO_FEEDBACK.itemsize
    h["telemetry_bytes"] = records.TELEMETRY.itemsize
    h["creator_pid"], h["created_ns"] = creator_pid, created_ns
    h["instance"] = instance.encode()
    h["header_crc32"] = header_crc(h.tobytes())
    return h


def header_problem(buf, file_bytes: int) -> str | None:
    """What makes the segment's bytes ``buf`` (``file_bytes`` long) unusable, or None.

    Checked in this order, so that the message says which: too short, not initialised (magic
    0: its creator is still writing it), not a DPRAM (magic), corrupted (checksum), built
    from other sources (map or records version, record sizes), sizes that do not add up.
    """
    if file_bytes < HEADER.itemsize:
        return f"too short: {file_bytes} bytes, expected at least {HEADER.itemsize} (a header)"
    h = read_header(buf)
    magic = int(h["magic"])
    if magic == 0:
        return "not initialised: magic 0 (its creator is still writing it, or died doing so)"
    if magic != MAGIC:
        return f"not a dual-port RAM: magic {magic:#018x}, expected {MAGIC:#018x}"
    crc = header_crc(buf)
    if int(h["header_crc32"]) != crc:
        return (f"header corrupted: header_crc32 {int(h['header_crc32']):#010x}, expected "
                f"{crc:#010x} (crc32 of its first {HEADER_CRC_OFFSET} bytes)")
    for key, ours in (("map_version", MAP_VERSION), ("records_version", records.LAYOUT_VERSION),
                      ("setpoint_bytes", records.SETPOINT.itemsize),
                      ("dynamics_bytes", records.DYNAMICS.itemsize),
                      ("feedback_bytes", records.SERVO_FEEDBACK.itemsize),
                      ("telemetry_bytes", records.TELEMETRY.itemsize)):
        if int(h[key]) != ours:
            return (f"another layout version: {key} {int(h[key])}, expected {ours} (the peer "
                    f"was built from other sources)")
    if int(h["flags"]) & ~FLAG_CRC32:
        return (f"another layout version: flags {int(h['flags']):#x}, expected bits of "
                f"{FLAG_CRC32:#x}")
    for key in ("fifo_capacity", "telemetry_capacity"):
        n = int(h[key])
        if n < 2 or n & (n - 1):
            return f"header corrupted: {key} {n}, expected a power of two >= 2"
    m = header_map(h)
    for key, ours in (("header_bytes", m.header_bytes), ("segment_bytes", m.segment_bytes)):
        if int(h[key]) != ours:
            return f"header corrupted: {key} {int(h[key])}, expected {ours} for its capacities"
    if file_bytes != m.segment_bytes:
        return f"size {file_bytes} bytes, expected {m.segment_bytes} (its header's map)"
    return None
