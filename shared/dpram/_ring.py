"""The telemetry ring: the DSP writes one records.TELEMETRY every tick, the PC drains it.

The writer never waits for the reader: when the reader falls behind by more than the ring,
the oldest records are overwritten, and the reader counts each one it never got as lost.
The writer's ``count`` word (records written so far) is the only shared counter; the reader's
position is its own. Record ``n`` lives in slot ``n & (capacity - 1)``, a seqlock block whose
``seq`` is ``2n + 1`` while record ``n`` is written and ``2n + 2`` once it is whole, so a
reader knows not only that a slot is whole but which record it holds: a slot already holding
a later record (lapped) is lost, counted, and skipped, never read as the record expected.

A new reader starts with the oldest record the ring still holds, and ``lost`` counts only
records written after it attached that it missed: the history before its attach (records
the ring had already let go, or lets go before the first read) was never its to read.
So ``read + lost + lag() + before_attach == written``, ``before_attach`` counting every
record of before the attach it did not read (those the ring had let go already among them).
The writer keeps its count locally (a count word overwritten in the segment is not read
back: the next write stores the true one).
"""

from __future__ import annotations

import zlib

import numpy as np

from shared.dpram._seqlock import _BAD_RECORD, _EMPTY, _OK, _TORN, RecordBytes, Status, slot_views

_crc32 = zlib.crc32


class _Slots:
    __slots__ = ("capacity", "_mask", "_count", "_slots", "_crc")

    def __init__(self, buf: memoryview, count: int, slots: int, slot_bytes: int,
                 capacity: int, dtype: np.dtype, checksum: bool):
        self.capacity = capacity
        self._crc = checksum
        self._mask = capacity - 1
        self._count = buf[count:count + 8].cast("Q")
        self._slots = slot_views(buf, slots, slot_bytes, capacity, dtype.itemsize)

    def written(self) -> int:
        """Records written so far."""
        return self._count[0]


class RingWriter(_Slots):
    """The DSP's end: ``write`` one record a tick; it never waits and never fails for a
    slow reader (continues the ring's count when re-attached). ``count``: records written."""

    __slots__ = ("_src", "count")

    def __init__(self, *args):
        super().__init__(*args)
        self._src = RecordBytes(args[-2])
        self.count = self._count[0]

    def write(self, rec) -> Status:
        """Append ``rec`` (one records.TELEMETRY), overwriting the oldest slot if need be."""
        b = self._src
        src = b.view if rec is b.rec else b.get(rec)
        if src is None:
            return _BAD_RECORD
        n = self.count
        ctl, data = self._slots[n & self._mask]
        ctl[0] = 2 * n + 1
        data[:] = src
        if self._crc:
            ctl[1] = _crc32(src)
        ctl[0] = 2 * n + 2
        self._count[0] = self.count = n + 1
        return _OK


class RingReader(_Slots):
    """The PC's end. ``next``: the number of the record it reads next; ``lost``: records
    written since it attached, overwritten before it read them; ``before_attach``: records
    of before its attach it never got (not lost: never its to read); ``retries``/``torn``
    as for a mailbox reader."""

    __slots__ = ("_dst", "_rows", "_attempts", "next", "lost", "retries", "torn", "attached",
                 "before_attach")

    def __init__(self, buf: memoryview, count: int, slots: int, slot_bytes: int,
                 capacity: int, dtype: np.dtype, checksum: bool, attempts: int):
        super().__init__(buf, count, slots, slot_bytes, capacity, dtype, checksum)
        self._dst = RecordBytes(dtype, writable=True)
        self._rows = (None, [])
        self._attempts = range(attempts)
        # A new reader starts with what the ring still holds; what it misses of that is not lost.
        self.attached = self._count[0]
        self.next = max(0, self.attached - capacity)
        self.lost = 0
        self.before_attach = self.next          # already let go by the ring
        self.retries = 0
        self.torn = 0

    def lag(self) -> int:
        """Records written and not yet read (may exceed the capacity: those are being lost)."""
        return self._count[0] - self.next

    def read(self, out) -> Status:
        """Copy the oldest unread record into ``out``: OK, EMPTY (none; ``out`` untouched) or
        TORN (none this time; ``out`` unspecified). Skipped records add to ``lost``."""
        b = self._dst
        dst = b.view if out is b.rec else b.get(out)
        return _BAD_RECORD if dst is None else self._read(dst)

    def _read(self, dst: memoryview) -> Status:
        cap = self.capacity
        for _ in self._attempts:
            written = self._count[0]
            n = self.next
            if n >= written:
                return _EMPTY
            if written - n > cap:
                # Overwritten: the writer is already past them.
                self._skip(n, written - cap)
                self.next = n = written - cap
            ctl, data = self._slots[n & self._mask]
            want = 2 * n + 2
            seq = ctl[0]
            if seq > want:
                # The writer is already (re)writing this slot with a later record.
                self._skip(n, n + 1)
                self.next = n + 1
                continue
            if seq == want:
                dst[:] = data
                crc = ctl[1]
                if ctl[0] == want and (not self._crc or _crc32(dst) == crc):
                    self.next = n + 1
                    return _OK
            self.retries += 1
        self.torn += 1
        return _TORN

    def _skip(self, n: int, to: int) -> None:
        """Records n..to-1 are gone: lost from the attach on, before it not."""
        after = max(0, to - max(n, self.attached))
        self.lost += after
        self.before_attach += to - n - after

    def drain(self, out: np.ndarray) -> int:
        """Read up to ``len(out)`` records into the rows of ``out`` (a caller-owned 1-d array of
        the ring's dtype), oldest first; returns how many (0..len(out); -1: ``out`` is not
        such an array). Stops at the first EMPTY or TORN."""
        rows = self._row_views(out)
        if rows is None:
            return -1
        k = 0
        for row in rows:
            if self._read(row) is not _OK:
                break
            k += 1
        return k

    def _row_views(self, out) -> list[memoryview] | None:
        if out is self._rows[0]:
            return self._rows[1]
        dtype = self._dst.dtype
        if not (isinstance(out, np.ndarray) and out.dtype == dtype and out.ndim == 1
                and out.flags.c_contiguous and out.flags.writeable):
            return None
        flat = memoryview(out.view(np.uint8))
        size = dtype.itemsize
        self._rows = (out, [flat[i * size:(i + 1) * size] for i in range(len(out))])
        return self._rows[1]
