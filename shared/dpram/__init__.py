"""The dual-port RAM: a shared-memory segment the PC and the DSP meet in and never wait on.

One named segment, ``/dev/shm/spm-<instance>`` (mode 0600), with a fixed, versioned map built
from ``shared.records`` (``_map``): a header, each side's words (PID, heartbeat, state,
faults, command word), the dynamics and feedback mailboxes (seqlocks, ``_seqlock``), the
setpoint FIFO (single producer, single consumer, ``_fifo``), the telemetry ring (overwrites
the oldest, counts the lost, ``_ring``) and a doorbell FIFO beside it (``_doorbell``). The
creator owns removal (``_segment``); :class:`Dpram` is one side's view. The protocols and why
they are safe in CPython: docs/dual-port-ram.md.

Imports nothing of the project but ``shared.records``, ``shared.clock`` and ``shared.errors``.
"""

from shared.dpram._doorbell import Doorbell
from shared.dpram._dpram import (
    Command,
    CommandResult,
    Dpram,
    Refusal,
    command_word_problem,
    pack_command,
    unpack_command,
)
from shared.dpram._fifo import FifoConsumer, FifoProducer
from shared.dpram._map import (
    HEADER,
    MAGIC,
    MAP_VERSION,
    PID_MAX,
    SIDE,
    SIDE_FIELDS,
    SegmentMap,
    Side,
    segment_map,
)
from shared.dpram._ring import RingReader, RingWriter
from shared.dpram._segment import (
    PREFIX,
    SHM_DIR,
    Segment,
    owner_problem,
    pid_alive,
    reap,
    segment_path,
)
from shared.dpram._seqlock import MailboxReader, MailboxWriter, Status

__all__ = [
    "HEADER", "MAGIC", "MAP_VERSION", "PID_MAX", "PREFIX", "SHM_DIR", "SIDE", "SIDE_FIELDS",
    "Command", "CommandResult", "Doorbell", "Dpram", "FifoConsumer", "FifoProducer",
    "MailboxReader", "MailboxWriter", "Refusal", "RingReader", "RingWriter", "Segment",
    "SegmentMap", "Side", "Status", "command_word_problem", "owner_problem", "pack_command",
    "pid_alive", "reap", "segment_map", "segment_path", "unpack_command",
]
