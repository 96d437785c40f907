"""Rows of a logged run a chunk at a time, in bounded memory.

A run's log is memory-mapped when large (``load_run``); reading every row of a map leaves
each page it touched resident (an hour's telemetry is 2.3 GB), so ``row_chunks`` copies one
chunk out and, once the caller is done with it, tells the kernel it may drop those pages of
the map (``MADV_DONTNEED``: file pages, read again if touched again).
"""

from __future__ import annotations

import mmap
from collections.abc import Iterator

import numpy as np

# Rows a chunk of a report: 8192 telemetry rows are 5 MB, with the report's per-row
# arrays and temporaries of them (~2.5 kB a row) ~25 MB, whatever the run's length.
REPORT_CHUNK_ROWS = 8_192


def _release(rows: np.memmap, a: int, b: int) -> None:
    """Let the kernel drop the pages of the map under rows a .. b (best effort)."""
    mm = getattr(rows, "_mmap", None)
    if mm is None or not hasattr(mm, "madvise"):
        return
    # numpy maps from the offset rounded down to the allocation granularity.
    base = rows.offset % mmap.ALLOCATIONGRANULARITY
    lo = (base + a * rows.itemsize) // mmap.PAGESIZE * mmap.PAGESIZE
    hi = min(len(mm), base + b * rows.itemsize)
    if hi > lo:
        try:
            mm.madvise(mmap.MADV_DONTNEED, lo, hi - lo)
        except (OSError, ValueError):
            pass


def row_chunks(rows: np.ndarray, chunk_rows: int = REPORT_CHUNK_ROWS
               ) -> Iterator[tuple[int, np.ndarray]]:
    """(first row, a copy of rows[first:first + chunk_rows]) for each chunk of ``rows``
    ((n,) records, a memory map or an array) in order; a map's pages of a chunk are
    released when the next is asked for."""
    if chunk_rows < 1:
        raise ValueError(f"chunk_rows: found {chunk_rows}, expected at least 1")
    mapped = isinstance(rows, np.memmap)
    for a in range(0, len(rows), chunk_rows):
        b = min(len(rows), a + chunk_rows)
        yield a, np.array(rows[a:b])
        if mapped:
            _release(rows, a, b)
