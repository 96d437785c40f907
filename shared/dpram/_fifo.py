"""The setpoint FIFO: a single-producer / single-consumer ring of records.SETPOINT entries.

Two free-running counters, each in its own cache line and each written by one side only:
``head`` (entries pushed so far, the PC's) and ``tail`` (entries popped so far, the DSP's).
Entry ``n`` lives in slot ``n & (capacity - 1)``; the level is ``head - tail`` (0 empty,
``capacity`` full). A slot is a crc32 word and the entry's bytes.

Producer: if ``head - tail == capacity`` the push is refused (FULL: the PC is too far ahead;
nothing is overwritten, the DSP's next entries are intact); else it writes the slot (entry,
then crc) and only then advances ``head``. Consumer: if ``tail == head`` the FIFO has run dry
(EMPTY: an underflow, the DSP's supervisor decides to hold); else it copies the slot, checks
its crc, and only then advances ``tail``, which hands the slot back. Neither side ever waits.
Each end keeps its own counter locally and only stores it (a word overwritten in the segment
is never read back as its own); the other's counter is range-checked before use: a level
below 0 or above the capacity is CORRUPT, never an index.
On x86-64 the stores are seen in order, so the slot is whole once ``head`` says so (the crc
is off there by default); on a weaker memory order the crc refuses a slot seen before its
bytes (TORN, ``tail`` not advanced: the next pop retries).
"""

from __future__ import annotations

import zlib

import numpy as np

from shared.dpram import _kernels as _k
from shared.dpram._map import FIFO_CONTROL_BYTES
from shared.dpram._seqlock import (
    _BAD_RECORD,
    _CORRUPT,
    _EMPTY,
    _FULL,
    _OK,
    _TORN,
    RecordBytes,
    Status,
    slot_views,
)

_crc32 = zlib.crc32
_POPPED = (_OK, _EMPTY, _TORN, _CORRUPT)      # by the kernel's POP_* code
assert (_k.POP_OK, _k.POP_EMPTY, _k.POP_TORN, _k.POP_CORRUPT) == (0, 1, 2, 3)


class _Ring:
    """Views of the FIFO's counters and slots shared by both ends."""

    __slots__ = ("capacity", "_mask", "_head", "_tail", "_slots", "_crc")

    def __init__(self, buf: memoryview, head: int, tail: int, slots: int, slot_bytes: int,
                 capacity: int, dtype: np.dtype, checksum: bool):
        self.capacity = capacity
        self._crc = checksum
        self._mask = capacity - 1
        self._head = buf[head:head + 8].cast("Q")
        self._tail = buf[tail:tail + 8].cast("Q")
        self._slots = slot_views(buf, slots, slot_bytes, capacity, dtype.itemsize,
                                 FIFO_CONTROL_BYTES)

    def level(self) -> int:
        """Entries waiting (pushed, not yet popped): 0..capacity."""
        return self._head[0] - self._tail[0]


class FifoProducer(_Ring):
    """The PC's end: ``push``. ``full``: pushes refused because the FIFO was full."""

    __slots__ = ("_src", "full", "head")

    def __init__(self, *args):
        super().__init__(*args)
        self._src = RecordBytes(args[-2])
        self.full = 0
        self.head = self._head[0]

    def push(self, entry) -> Status:
        """Append ``entry`` (one records.SETPOINT): OK, FULL (not pushed) or CORRUPT (the
        consumer's counter is out of range: not pushed). Never waits."""
        b = self._src
        src = b.view if entry is b.rec else b.get(entry)
        if src is None:
            return _BAD_RECORD
        head = self.head
        level = head - self._tail[0]
        if level >= self.capacity:
            if level > self.capacity:
                return _CORRUPT
            self.full += 1
            return _FULL
        if level < 0:
            return _CORRUPT
        crc, data = self._slots[head & self._mask]
        data[:] = src
        if self._crc:
            crc[0] = _crc32(src)
        self._head[0] = self.head = head + 1
        return _OK

    def withdraw(self) -> int:
        """Take back every entry not yet popped (``head`` set back to ``tail``: still the
        producer's own word); how many. Only while the consumer does not pop (the DSP pops
        in RUNNING and on the tick that takes a RUN: e.g. in HOLD with no RUN posted), or a
        pop in between could pass a withdrawn entry."""
        tail = self._tail[0]
        n = self.head - tail
        if not 0 <= n <= self.capacity:     # the consumer's counter out of range: keep all
            return 0
        self._head[0] = self.head = tail    # the local copy too: the next push goes there
        return n


class FifoConsumer(_Ring):
    """The DSP's end: ``pop`` (compiled: ``shared.dpram._kernels.fifo_pop``, which the servo
    tick calls too). ``underflows``: pops that found it empty; ``torn``: pops that found a
    slot whose crc did not match its bytes (not popped); ``tail``: entries popped. The
    counters live in the int64 vector ``counters`` (the kernel's ``st``)."""

    __slots__ = ("_dst", "_out", "seg", "geometry", "counters")

    def __init__(self, buf: memoryview, head: int, tail: int, slots: int, slot_bytes: int,
                 capacity: int, dtype: np.dtype, checksum: bool):
        super().__init__(buf, head, tail, slots, slot_bytes, capacity, dtype, checksum)
        if (head | tail | slots | slot_bytes | dtype.itemsize) % 8:
            raise ValueError(f"FIFO at bytes {head}, {tail}, {slots} (slots of {slot_bytes}, "
                             f"entries of {dtype.itemsize}): expected whole words")
        self._dst = RecordBytes(dtype, writable=True)
        self._out = (None, None)
        self.seg = np.frombuffer(buf, np.int64, len(buf) // 8)
        geo = np.zeros(_k.G_N, np.int64)
        geo[[_k.G_HEAD, _k.G_TAIL, _k.G_SLOTS, _k.G_SLOT_WORDS, _k.G_CAPACITY, _k.G_CRC]] = (
            head // 8, tail // 8, slots // 8, slot_bytes // 8, capacity, int(checksum))
        self.geometry = geo
        self.counters = np.zeros(_k.S_N, np.int64)
        self.counters[_k.S_TAIL] = self._tail[0]

    @property
    def tail(self) -> int:
        return int(self.counters[_k.S_TAIL])

    @property
    def underflows(self) -> int:
        return int(self.counters[_k.S_UNDERFLOWS])

    @property
    def torn(self) -> int:
        return int(self.counters[_k.S_TORN])

    def level(self) -> int:
        """Entries waiting, 0..capacity; -1 when the producer's ``head`` is out of range (a
        corrupt word: behind ``tail``, or more than the capacity ahead of it)."""
        level = self._head[0] - self.tail
        return level if 0 <= level <= self.capacity else -1

    def discard(self) -> int:
        """Empty the FIFO from the consumer's end (``tail`` up to ``head``); returns the
        entries dropped (-1, nothing dropped, when ``head`` is out of range)."""
        level = self.level()
        if level > 0:
            tail = self.tail + level
            self.counters[_k.S_TAIL] = tail
            self._tail[0] = tail
        return level

    def pop(self, out) -> Status:
        """Take the oldest entry into ``out``: OK, EMPTY (underflow; ``out`` untouched),
        TORN (not taken; ``out`` unspecified) or CORRUPT (``head`` out of range; not taken,
        ``out`` untouched). Never waits."""
        words = self._out[1] if out is self._out[0] else self._words(out)
        if words is None:
            return _BAD_RECORD
        return _POPPED[_k.fifo_pop(self.seg, self.geometry, self.counters, words)]

    def _words(self, out):
        """The int64 view of the record ``out`` (None: not one writable record of the FIFO's
        dtype), kept while the caller passes the same record."""
        if self._dst.get(out) is None:
            return None
        self._out = (out, out.reshape(1).view(np.int64))
        return self._out[1]
