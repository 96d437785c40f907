"""A seqlock mailbox: one writer that never waits, readers that never accept a torn copy.

A block is two 8-byte words and a payload: ``seq`` (odd while a write is under way, even
when it is done, ``seq / 2`` writes so far) and ``crc32`` (of the payload as written, when
the segment's FLAG_CRC32 is set; else 0), then the record's bytes. The writer stores seq+1,
the payload, the crc, seq+2. A reader loads seq (odd: retry), copies the payload into its
own record, loads the crc, loads seq again: the copy is whole only if seq did not move (and,
with the flag, the copy's crc32 is the stored one); otherwise it retries, a bounded number
of times, and then reports TORN with its record unspecified.

Why this holds in CPython (docs/dual-port-ram.md has the long form): each word is one
aligned 8-byte store or load (memoryview of format 'Q'); the payload is copied with
memcpy (memoryview slice assignment); on x86-64 (TSO) stores become visible in program
order and loads are not reordered with loads, so seq brackets the payload. On a weaker
order (aarch64) the brackets can leak; the crc32 of the payload then still refuses a mix of
two writes (all but 2^-32 of them), so a reader gets a whole record, at worst one write old.
The crc is on by default except on x86-64 (config ``dpram.checksum``; the creator decides).

Hot path: ``write``, ``read`` and ``read_new`` take caller-owned records (0-d arrays of the
block's dtype), allocate nothing that outlives the call and never raise: a record of another
dtype gets Status.BAD_RECORD.
"""

from __future__ import annotations

import enum
import zlib

import numpy as np

from shared.dpram._map import CONTROL_BYTES

_crc32 = zlib.crc32


class Status(enum.IntEnum):
    """Outcome of one hot-path call (the call never raises)."""

    OK = 0              # done: a new record was read, written, pushed or popped
    SAME = 1            # mailbox read: whole, but the same write as this reader's last read
    EMPTY = 2           # nothing to read: mailbox never written, FIFO or ring empty
    FULL = 3            # FIFO full: the entry was not pushed
    TORN = 4            # every attempt found a write under way (or a bad checksum): no data
    BAD_RECORD = 5      # the record passed is not one record of the block's dtype
    CORRUPT = 6         # a counter of the peer's out of its range (FIFO level < 0 or > capacity)


# Module constants: an enum member looked up on its class costs ~0.1 us a time in 3.11.
_OK, _SAME, _EMPTY, _FULL, _TORN, _BAD_RECORD, _CORRUPT = Status


class RecordBytes:
    """The byte view of the last record a caller passed (a cache: one identity check a call).

    ``get(rec)`` returns a memoryview of ``rec``'s bytes, or None when ``rec`` is not one
    C-contiguous record of ``dtype`` (or, for a reader's ``writable`` record, is read-only);
    the view is built on the first call with a record and reused while the caller passes the
    same record. The hot path checks ``rec is b.rec`` and takes ``b.view`` itself, calling
    ``get`` only on a miss (a call is ~8 % of a mailbox write).
    """

    __slots__ = ("dtype", "_writable", "rec", "view")

    def __init__(self, dtype: np.dtype, writable: bool = False):
        self.dtype = dtype
        self._writable = writable
        self.rec = None
        self.view = None

    def get(self, rec) -> memoryview | None:
        if rec is self.rec:
            return self.view
        if not (isinstance(rec, np.ndarray) and rec.dtype == self.dtype and rec.shape == ()
                and rec.flags.c_contiguous and (rec.flags.writeable or not self._writable)):
            return None
        self.rec, self.view = rec, memoryview(rec.reshape(1).view(np.uint8))
        return self.view


def block_views(buf: memoryview, offset: int, payload_bytes: int,
                control_bytes: int = CONTROL_BYTES) -> tuple[memoryview, ...]:
    """The control words ('Q': seq, crc32 of a seqlock block or ring slot; the crc32 alone
    of a FIFO slot) and the payload bytes of the block at ``offset``."""
    data = offset + control_bytes
    return buf[offset:data].cast("Q"), buf[data:data + payload_bytes]


def slot_views(buf: memoryview, slots: int, slot_bytes: int, capacity: int,
               payload_bytes: int, control_bytes: int = CONTROL_BYTES) -> list[tuple]:
    """``block_views`` of each of the ``capacity`` slots from offset ``slots``, in order."""
    return [block_views(buf, at, payload_bytes, control_bytes)
            for at in range(slots, slots + capacity * slot_bytes, slot_bytes)]


class MailboxWriter:
    """The one writer of a seqlock block (continues the block's sequence when re-attached;
    its sequence is its own from then on: a word overwritten in the segment is not read
    back). ``reset`` empties the block (seq 0: EMPTY for every reader)."""

    __slots__ = ("_ctl", "_data", "_src", "_crc", "seq")

    def __init__(self, buf: memoryview, offset: int, dtype: np.dtype, checksum: bool):
        self._ctl, self._data = block_views(buf, offset, dtype.itemsize)
        self._src = RecordBytes(dtype)
        self._crc = checksum
        # A writer that died mid-write left seq odd: round up so the next write is whole.
        self.seq = self._ctl[0] + (self._ctl[0] & 1)

    def write(self, rec) -> Status:
        """Publish ``rec`` (one record of the block's dtype). Never waits."""
        b = self._src
        src = b.view if rec is b.rec else b.get(rec)
        if src is None:
            return _BAD_RECORD
        ctl = self._ctl
        seq = self.seq
        ctl[0] = seq + 1
        self._data[:] = src
        if self._crc:
            ctl[1] = _crc32(src)
        ctl[0] = self.seq = seq + 2
        return _OK

    def reset(self) -> None:
        """Empty the block: ``seq`` 0, so that no reader takes what an earlier writer left
        (a PC's model, when the next PC attaches or this one detaches)."""
        self._ctl[0] = self.seq = 0


class MailboxReader:
    """A reader of a seqlock block. ``seq``: the sequence of its last whole read (0: none);
    ``retries``: torn attempts detected and retried; ``torn``: reads that gave up."""

    __slots__ = ("_ctl", "_data", "_dst", "_crc", "_attempts", "seq", "retries", "torn")

    def __init__(self, buf: memoryview, offset: int, dtype: np.dtype, checksum: bool,
                 attempts: int):
        self._ctl, self._data = block_views(buf, offset, dtype.itemsize)
        self._dst = RecordBytes(dtype, writable=True)
        self._crc = checksum
        self._attempts = range(attempts)
        self.seq = 0
        self.retries = 0
        self.torn = 0

    def reset(self) -> None:
        """Forget the last read (a new writer, e.g. a new PC, starts its own sequence)."""
        self.seq = 0

    def writes(self) -> int:
        """Writes completed so far (``seq // 2`` of the block, as it is now)."""
        return self._ctl[0] >> 1

    def read(self, out) -> Status:
        """Copy the latest whole record into ``out``: OK (a new write), SAME (the write this
        reader had already read), EMPTY (never written; ``out`` untouched) or TORN."""
        b = self._dst
        dst = b.view if out is b.rec else b.get(out)
        if dst is None:
            return _BAD_RECORD
        ctl, data = self._ctl, self._data
        for _ in self._attempts:
            seq = ctl[0]
            if seq == 0:
                return _EMPTY
            if not seq & 1:
                dst[:] = data
                crc = ctl[1]
                if ctl[0] == seq and (not self._crc or _crc32(dst) == crc):
                    if seq == self.seq:
                        return _SAME
                    self.seq = seq
                    return _OK
            self.retries += 1
        self.torn += 1
        return _TORN

    def read_new(self, out) -> Status:
        """``read``, but SAME without touching ``out`` when the block's sequence is still the
        one this reader last read whole (no copy, no checksum: the servo tick's path, where
        the PC writes a new model every few ticks). OK, EMPTY, TORN and BAD_RECORD as
        ``read``. Use ``read`` where SAME must (re)fill ``out``."""
        seq = self.seq
        if seq and self._ctl[0] == seq:     # seq even and nonzero: a whole write, already read
            return _SAME
        return self.read(out)
