"""A NumPy ``.npy`` file written as a stream of rows, loadable after every flush.

An ``.npy`` file is a header (magic, version, a Python-literal dict with the dtype, the order
and the shape) followed by the raw rows. Written as a stream, the row count is unknown until
the end: the header is written with room for the largest count (padded with spaces, as
numpy's own writer pads it) and rewritten in place after each chunk of rows has been
written. The header never counts a row that is not in the file, so a process killed at any
moment leaves a file that ``np.load`` reads up to its last flush (rows written after it are
beyond the header's count and ignored). Data go to the OS at each flush (``flush``, not
``fsync``): a crash of the process loses nothing flushed, a power cut may.
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np

_MAGIC = b"\x93NUMPY"
# Room for any row count: the header is sized for this many digits.
_MAX_COUNT_DIGITS = 20
# numpy aligns the data after the header to 64 bytes (np.lib.format.ARRAY_ALIGN).
_ALIGN = 64


def _header(descr: str, count: int, size: int | None = None) -> bytes:
    """The version-1.0 header of ``count`` rows, padded to ``size`` bytes (default: the size
    that any count up to 20 digits fits in, rounded up to the 64-byte alignment)."""
    body = f"{{'descr': {descr}, 'fortran_order': False, 'shape': ({count},), }}"
    if size is None:
        longest = len(body) - len(str(count)) + _MAX_COUNT_DIGITS
        size = -(-(len(_MAGIC) + 4 + longest + 1) // _ALIGN) * _ALIGN
    pad = size - len(_MAGIC) - 4 - len(body) - 1
    if pad < 0:
        raise ValueError(f"npy header: found {len(body)} characters, expected at most "
                         f"{size - len(_MAGIC) - 5}")
    text = (body + " " * pad + "\n").encode("latin1")
    if len(text) > 0xFFFF:
        raise ValueError(f"npy header: found {len(text)} bytes, expected at most 65535 (the "
                         "dtype's description is too long for a version-1.0 header)")
    return _MAGIC + b"\x01\x00" + struct.pack("<H", len(text)) + text


class NpyStream:
    """Rows of one structured dtype appended to ``path`` (an ``.npy`` file of shape (n,)).

    ``append(rows)`` copies into a buffer of ``chunk_rows`` rows and writes the buffer when it
    is full (one ``write`` and one header rewrite per chunk); ``flush()`` writes what is
    buffered; ``close()`` flushes and closes. ``rows`` counts the rows appended so far,
    ``rows_on_disk`` those the header counts. Raises only OSError (a real I/O error).
    """

    def __init__(self, path: Path, dtype: np.dtype, chunk_rows: int = 1024):
        if chunk_rows < 1:
            raise ValueError(f"chunk_rows: found {chunk_rows}, expected at least 1")
        self.path = Path(path)
        self.dtype = np.dtype(dtype)
        self._descr = repr(np.lib.format.dtype_to_descr(self.dtype))
        self._size = len(_header(self._descr, 0))
        self._buffer = np.zeros(chunk_rows, self.dtype)
        self._bytes = self._buffer.view(np.uint8).reshape(chunk_rows, self.dtype.itemsize)
        self._buffered = 0
        self.rows = 0
        self.rows_on_disk = 0
        self._file = open(self.path, "wb")
        self._file.write(_header(self._descr, 0, self._size))
        self._file.flush()

    def append(self, rows: np.ndarray) -> None:
        """Copy ``rows`` ((n,) or one 0-d record of the stream's dtype) into the stream."""
        rows = rows.reshape(-1) if rows.ndim == 0 else rows
        n, cap = rows.shape[0], self._buffer.shape[0]
        # Contiguous rows of the stream's dtype (every drain and model) are copied as bytes:
        # numpy copies a structured row field by field, 7 to 20 x slower (8 us a TELEMETRY row).
        if rows.dtype == self.dtype and rows.flags.c_contiguous:
            src, dst = rows.view(np.uint8).reshape(n, self.dtype.itemsize), self._bytes
        else:
            src, dst = rows, self._buffer
        done = 0
        while done < n:
            take = min(n - done, cap - self._buffered)
            dst[self._buffered:self._buffered + take] = src[done:done + take]
            self._buffered += take
            done += take
            if self._buffered == cap:
                self.flush()
        self.rows += n

    def flush(self) -> None:
        """Write the buffered rows, then the header that counts them (in that order)."""
        if self._buffered:
            self._file.write(self._buffer[:self._buffered].data)
            self._file.flush()
            self.rows_on_disk += self._buffered
            self._buffered = 0
            self._file.seek(0)
            self._file.write(_header(self._descr, self.rows_on_disk, self._size))
            self._file.seek(0, 2)
            self._file.flush()

    def close(self) -> None:
        """Flush and close (again: nothing)."""
        if not self._file.closed:
            try:
                self.flush()
            finally:
                self._file.close()
