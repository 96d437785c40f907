"""Reading numeric CSV tables in chunks into one preallocated array.

The text is read a few MiB at a time and parsed by numpy's C parser (``np.loadtxt``), so
memory stays near the table itself (8 bytes a number) whatever the file's size. Only a chunk
that the fast parser refuses goes through the per-field parser, whose message then names the
row, column and value.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import BinaryIO

import numpy as np

from shared.errors import SpmError

# Fifty million rows (14 h at 1 kHz; 2.8 GB for t and six leg lengths) is the most a table
# may hold: more is a mistake in the file, not a job.
MAX_ROWS = 50_000_000
_CHUNK_BYTES = 1 << 22
_BOM = b"\xef\xbb\xbf"


class CsvError(SpmError, ValueError):
    """A CSV input that cannot be used; the message names source, row, column and value."""


@dataclass(frozen=True)
class CsvSchema:
    """Which columns a table must, may and may not have.

    ``required`` columns must all be present; each of ``groups`` is all present or all
    absent; nothing else is allowed.
    """

    required: tuple[str, ...]
    groups: tuple[tuple[str, ...], ...] = ()
    min_rows: int = 1

    @property
    def known(self) -> tuple[str, ...]:
        return self.required + tuple(name for group in self.groups for name in group)


@dataclass(frozen=True, eq=False)
class CsvTable:
    """The columns read (name -> (N,) float64 view into one (N, columns) array) and each
    row's 1-based line number in the source, ``lines`` (N,) int64."""

    source: str
    columns: dict[str, np.ndarray]
    lines: np.ndarray

    def has(self, names: Sequence[str]) -> bool:
        return all(name in self.columns for name in names)

    def stack(self, names: Sequence[str]) -> np.ndarray:
        """The named columns side by side, (N, len(names)), C-contiguous."""
        return np.column_stack([self.columns[name] for name in names])

    def check_increasing(self, name: str = "t") -> None:
        """Column ``name`` starts at >= 0 and strictly increases, or CsvError names the row."""
        t, lines = self.columns[name], self.lines
        where = f"{self.source}: row {{}}, column {name!r}"
        if t[0] < 0.0:
            raise CsvError(f"{where.format(lines[0])}: found {float(t[0])!r}, expected a "
                           "time >= 0 s")
        bad = np.flatnonzero(~(t[1:] > t[:-1]))
        if bad.size:
            k = int(bad[0])
            raise CsvError(f"{where.format(lines[k + 1])}: found {float(t[k + 1])!r}, expected "
                           f"a time after {float(t[k])!r} s of row {lines[k]} (times must "
                           "strictly increase)")


def read_csv_text(text: str, schema: CsvSchema, source: str = "<string>",
                  max_rows: int = MAX_ROWS) -> CsvTable:
    """Parse CSV ``text`` against ``schema``; ``source`` prefixes every error message."""
    data = text.encode("utf-8", "surrogatepass")
    return _read(io.BytesIO(data), data.count(b"\n") + 1, schema, source, max_rows, bom=False)


def read_csv_file(path, schema: CsvSchema, max_rows: int = MAX_ROWS) -> CsvTable:
    """Read the UTF-8 CSV file at ``path`` (a byte-order mark is allowed, as spreadsheets
    write it); OSError if it cannot be opened, CsvError if it is not such a table."""
    with open(path, "rb") as f:
        capacity = _count_lines(f)
        f.seek(0)
        return _read(f, capacity, schema, str(path), max_rows, bom=True)


def _count_lines(f: BinaryIO) -> int:
    """Newlines in the file plus one: the most rows it can hold (to preallocate once)."""
    n = 1
    while chunk := f.read(_CHUNK_BYTES):
        n += chunk.count(b"\n")
    return n


class _Parser:
    """The state of one read: header, the preallocated table, rows filled so far."""

    def __init__(self, capacity: int, schema: CsvSchema, source: str, max_rows: int):
        self.capacity, self.schema, self.source, self.max_rows = capacity, schema, source, max_rows
        self.names: list[str] = []
        self.table = np.empty((0, 0))
        self.lines = np.empty(0, dtype=np.int64)
        self.rows = 0

    def feed(self, text: str, first_line: int) -> None:
        """Parse whole lines ``text`` whose first is line ``first_line`` (1-based)."""
        if self.names and "#" not in text and text.strip():
            # The common chunk: data rows only, one a line; numpy parses the text as it is.
            count = text.count("\n") + 1
            block = self._fast(text, count)
            if block is not None:
                self._store(block, np.arange(first_line, first_line + count),
                            lambda k: text.split("\n")[k])
                return
        kept = [(first_line + i, line) for i, line in enumerate(text.split("\n"))
                if line.strip() and not line.lstrip().startswith("#")]
        if not self.names and kept:
            line_no, line = kept.pop(0)
            self.names = _header(next(csv.reader([line])), line_no, self.schema, self.source)
            rows = min(self.capacity, self.max_rows + 1)   # np.empty: pages come when written
            self.table = np.empty((rows, len(self.names)))
            self.lines = np.empty(rows, dtype=np.int64)
        if not kept:
            return
        self._check_cap(len(kept))
        block = self._fast("\n".join(line for _, line in kept), len(kept))
        if block is None:
            block = np.array([_row(line, no, self.names, self.source) for no, line in kept])
        self._store(block, [no for no, _ in kept], lambda k: kept[k][1])

    def _check_cap(self, n: int) -> None:
        if self.rows + n > self.max_rows:
            raise CsvError(f"{self.source}: found more than {self.max_rows} data rows, expected "
                           f"at most {self.max_rows} (the row cap: split the file)")

    def _fast(self, text: str, rows: int) -> np.ndarray | None:
        """``rows`` rows by numpy's C parser; None where it refuses or finds another count
        (a blank line, a bad row: the per-line path then says which)."""
        try:
            block = np.loadtxt(io.StringIO(text), delimiter=",", quotechar='"', comments=None,
                               dtype=np.float64, ndmin=2)
        except ValueError:
            return None
        return block if block.shape == (rows, len(self.names)) else None

    def _store(self, block: np.ndarray, line_numbers, line_of) -> None:
        """Check and keep a parsed block; ``line_of(k)`` is the text of its row k."""
        n = len(block)
        self._check_cap(n)
        bad = ~np.isfinite(block)
        if bad.any():
            k, col = map(int, np.argwhere(bad)[0])
            field = next(csv.reader([line_of(k)]))[col].strip()
            raise CsvError(f"{self.source}: row {line_numbers[k]}, column "
                           f"{self.names[col]!r}: found {field!r}, expected a finite number")
        self.table[self.rows:self.rows + n] = block
        self.lines[self.rows:self.rows + n] = line_numbers
        self.rows += n

    def finish(self) -> CsvTable:
        if not self.names:
            raise CsvError(f"{self.source}: found no header row, expected one naming "
                           f"{', '.join(self.schema.required)}")
        if self.rows < self.schema.min_rows:
            raise CsvError(f"{self.source}: found {self.rows} data row(s), expected at least "
                           f"{self.schema.min_rows}")
        table = self.table[:self.rows]
        columns = {name: table[:, k] for k, name in enumerate(self.names)}
        return CsvTable(self.source, columns, self.lines[:self.rows])


def _read(f: BinaryIO, capacity: int, schema: CsvSchema, source: str, max_rows: int,
          bom: bool) -> CsvTable:
    parser = _Parser(capacity, schema, source, max_rows)
    carry, consumed, line_no = b"", 0, 1
    while True:
        chunk = f.read(_CHUNK_BYTES)
        if bom and consumed == 0 and not carry and chunk.startswith(_BOM):
            chunk, consumed = chunk[len(_BOM):], len(_BOM)
        data = carry + chunk
        # Whole lines only (at the end of the file, whatever is left).
        cut = data.rfind(b"\n") + 1 if chunk else len(data)
        body, carry = data[:cut], data[cut:]
        if body:
            try:
                text = body.decode("utf-8")
            except UnicodeDecodeError as exc:
                raise CsvError(f"{source}: found bytes that are not UTF-8 (at byte "
                               f"{consumed + exc.start}), expected a UTF-8 text file") from None
            # A CR of CRLF line ends is no part of the last field.
            parser.feed(text.replace("\r\n", "\n").removesuffix("\n"), line_no)
            line_no += body.count(b"\n")
            consumed += len(body)
        if not chunk:
            return parser.finish()


def _row(line: str, line_no: int, names: list[str], source: str) -> list[float]:
    fields = next(csv.reader([line]))
    if len(fields) != len(names):
        raise CsvError(f"{source}: row {line_no}: found {len(fields)} fields, expected "
                       f"{len(names)} ({', '.join(names)})")
    return [_number(f, line_no, n, source) for f, n in zip(fields, names)]


def _header(fields: list[str], line: int, schema: CsvSchema, source: str) -> list[str]:
    names = [field.strip() for field in fields]
    empty = [k + 1 for k, name in enumerate(names) if not name]
    if empty:
        trailing = " (a trailing comma?)" if empty == [len(names)] else ""
        raise CsvError(f"{source}: row {line}: found no name for column(s) {empty} of "
                       f"{len(names)}{trailing}, expected a name for every column: "
                       f"{', '.join(schema.required)} and the optional ones")
    repeated = sorted({name for name in names if names.count(name) > 1})
    if repeated:
        raise CsvError(f"{source}: row {line}: found column(s) {repeated} more than once, "
                       "expected each column once")
    unknown = [name for name in names if name not in schema.known]
    if unknown:
        raise CsvError(f"{source}: row {line}: found unknown column(s) {unknown}, expected "
                       f"only {', '.join(schema.known)}")
    missing = [name for name in schema.required if name not in names]
    if missing:
        raise CsvError(f"{source}: row {line}: missing column(s) {missing}, expected "
                       f"{', '.join(schema.required)}")
    for group in schema.groups:
        present = [name for name in group if name in names]
        if present and len(present) < len(group):
            absent = [name for name in group if name not in names]
            raise CsvError(f"{source}: row {line}: found column(s) {present} without {absent}, "
                           "expected all of the group or none")
    return names


def _number(text: str, line: int, column: str, source: str) -> float:
    where = f"{source}: row {line}, column {column!r}"
    try:
        value = float(text)
    except ValueError:
        raise CsvError(f"{where}: found {text.strip()!r}, expected a number") from None
    if not math.isfinite(value):
        raise CsvError(f"{where}: found {text.strip()!r}, expected a finite number")
    return value
