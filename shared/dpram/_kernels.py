"""The setpoint FIFO's pop compiled, and the crc32 it checks: the consumer's one definition
(``FifoConsumer.pop`` calls it; the servo tick's ``dsp_node._kernels.take_setpoint`` pops
through it in the same call as the setpoint's checks).

The segment is seen as int64 words (``seg``: every block starts on a 64-byte line and a FIFO
slot is a whole number of words); the FIFO's place in it is the int64 vector ``geo`` (G_*:
word indices of ``head``, ``tail`` and the first slot, a slot's words, the capacity, whether
slots carry a crc32) and the consumer's own counters the int64 vector ``st`` (S_*: ``tail``,
kept locally as in the Python ends; the underflows; the torn pops). The protocol is
shared.dpram._fifo's: ``head`` is loaded before the slot (x86-64 does not reorder loads
with loads; on a weaker order the crc refuses a slot seen before its bytes), ``tail`` is
stored only once the copy is whole. A head beyond 2^63 reads negative here: CORRUPT all the
same. Nothing allocates; nothing raises.
"""

from __future__ import annotations

import numpy as np
from numba import njit, types

from shared import numba_cache

numba_cache.install()  # before the first @njit (see shared.numba_cache)

# The FIFO's geometry and the consumer's counters (int64 vectors).
G_HEAD, G_TAIL, G_SLOTS, G_SLOT_WORDS, G_CAPACITY, G_CRC, G_N = range(7)
S_TAIL, S_UNDERFLOWS, S_TORN, S_N = range(4)
# A pop's outcome (FifoConsumer maps it to its Status).
POP_OK, POP_EMPTY, POP_TORN, POP_CORRUPT = range(4)


def _crc_table() -> np.ndarray:
    """The table of the reflected CRC-32 (polynomial 0xEDB88320: zlib's and the PC's)."""
    table = np.zeros(256, np.uint32)
    for n in range(256):
        c = n
        for _ in range(8):
            c = (c >> 1) ^ 0xEDB88320 if c & 1 else c >> 1
        table[n] = c
    return table


CRC_TABLE = _crc_table()

_W = types.int64[::1]


@njit(types.uint32(types.uint8[::1]), cache=True, nogil=True)
def crc32(data):                                                    # pragma: no cover
    """zlib.crc32 of ``data`` (the same value)."""
    c = np.uint32(0xFFFFFFFF)
    for b in data:
        c = CRC_TABLE[(c ^ b) & 0xFF] ^ (c >> np.uint32(8))
    return c ^ np.uint32(0xFFFFFFFF)


@njit(types.int64(_W, _W, _W, _W), cache=True, nogil=True)
def fifo_pop(seg, geo, st, out):                                    # pragma: no cover
    """Take the oldest entry of the FIFO into ``out`` (the entry's words): POP_OK, POP_EMPTY
    (an underflow, counted; ``out`` untouched), POP_TORN (its crc32 does not match its
    bytes: counted, not taken; ``out`` unspecified) or POP_CORRUPT (``head`` behind
    ``tail`` or more than the capacity ahead: not taken, ``out`` untouched)."""
    tail = st[S_TAIL]
    level = seg[geo[G_HEAD]] - tail
    if level <= 0 or level > geo[G_CAPACITY]:
        if level != 0:
            return POP_CORRUPT
        st[S_UNDERFLOWS] += 1
        return POP_EMPTY
    at = geo[G_SLOTS] + (tail & (geo[G_CAPACITY] - 1)) * geo[G_SLOT_WORDS]
    for i in range(out.size):
        out[i] = seg[at + 1 + i]
    if geo[G_CRC] and np.int64(crc32(out.view(np.uint8))) != seg[at] & 0xFFFFFFFF:
        st[S_TORN] += 1
        return POP_TORN
    st[S_TAIL] = tail + 1
    seg[geo[G_TAIL]] = tail + 1
    return POP_OK
