"""Writing numeric CSV tables in chunks, through a temporary file renamed at the end.

An output is written beside its final name as a hidden temporary file and renamed over it only
once complete, so an interrupted run (Ctrl-C, a full disk, a crash) never leaves a
half-written file under the final name, and a file that names one of the inputs is refused
before anything is written.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import TextIO

import numpy as np

from pc_host.csv_table._read import CsvError
from shared.files import replaced_atomically

_CHUNK_ROWS = 1 << 16


def write_csv_file(path: str | os.PathLike[str], header: Sequence[str],
                   columns: Sequence[np.ndarray], formats: Sequence[str] | None = None,
                   inputs: Iterable[str | os.PathLike[str]] = ()) -> None:
    """Write equal-length columns under ``header`` to ``path`` ('-' for standard output).

    Floats are written with 17 significant digits (``%.17g``) so that files round-trip
    exactly; ``formats`` gives another %-format per column. ``inputs`` are the files the
    command read: an output naming one of them is refused (CsvError) before anything is
    written. A file appears under its name only when complete; a device or a FIFO is written
    as it is, a directory refused (``shared.files.replaced_atomically``). Rows are bounded by
    what was read or sampled (``MAX_ROWS``, ``trajectory.MAX_SAMPLES``).
    """
    n = len(columns[0]) if columns else 0
    if len(header) != len(columns) or any(len(c) != n for c in columns):
        raise ValueError(f"write_csv_file: {len(header)} names for {len(columns)} columns of "
                         f"lengths {[len(c) for c in columns]}, expected equal counts")
    formats = list(formats) if formats is not None else ["%.17g"] * len(columns)
    check_output_path(path, inputs)
    with replaced_atomically(path, newline="") as f:    # '-', a device, a FIFO: as they are
        _write_rows(f, header, columns, formats, n)


def check_output_path(path: str | os.PathLike[str],
                      inputs: Iterable[str | os.PathLike[str]]) -> None:
    """CsvError if output ``path`` is one of the ``inputs`` (the same file, by any name);
    call it before long work, so that the refusal comes first."""
    if str(path) == "-":
        return
    target = Path(path)
    for source in inputs:
        src = Path(source)
        try:
            same = target.exists() and src.exists() and os.path.samefile(target, src)
        except OSError:
            same = False
        if same:
            raise CsvError(f"-o {target}: found the input file {src} itself, expected another "
                           "file (writing it would destroy the input)")


def _write_rows(f: TextIO, header: Sequence[str], columns: Sequence[np.ndarray],
                formats: Sequence[str], n: int) -> None:
    f.write(",".join(header) + "\n")
    row = ",".join(formats)
    for start in range(0, n, _CHUNK_ROWS):
        chunk = zip(*(np.asarray(c[start:start + _CHUNK_ROWS]).tolist() for c in columns))
        f.write("\n".join(row % values for values in chunk))
        f.write("\n")
