"""Numeric CSV tables with named columns, read with messages that name row, column and value.

The format every CSV input of ``spm`` shares: a header row naming the columns in any order,
then one row of numbers per sample; blank lines and lines starting with ``#`` are skipped;
errors name rows by their 1-based line number in the file.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from shared.errors import SpmError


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
    """The columns read (name -> (N,) float64) and each row's line number in the source."""

    source: str
    columns: dict[str, np.ndarray]
    lines: list[int]

    def has(self, names: Sequence[str]) -> bool:
        return all(name in self.columns for name in names)

    def stack(self, names: Sequence[str]) -> np.ndarray:
        """The named columns side by side, (N, len(names))."""
        return np.column_stack([self.columns[name] for name in names])

    def check_increasing(self, name: str = "t") -> None:
        """Column ``name`` starts at >= 0 and strictly increases, or CsvError names the row."""
        t, lines = self.columns[name].tolist(), self.lines
        where = f"{self.source}: row {{}}, column {name!r}"
        if t[0] < 0.0:
            raise CsvError(f"{where.format(lines[0])}: found {t[0]!r}, expected a time >= 0 s")
        for k in range(len(t) - 1):
            if not t[k + 1] > t[k]:
                raise CsvError(f"{where.format(lines[k + 1])}: found {t[k + 1]!r}, expected a "
                               f"time after {t[k]!r} s of row {lines[k]} (times must strictly "
                               "increase)")

def read_csv_text(text: str, schema: CsvSchema, source: str = "<string>") -> CsvTable:
    """Parse CSV ``text`` against ``schema``; ``source`` prefixes every error message."""
    names: list[str] | None = None
    rows: list[list[float]] = []
    lines: list[int] = []
    reader = csv.reader(io.StringIO(text))
    for fields in reader:
        line = reader.line_num
        if not fields or (len(fields) == 1 and not fields[0].strip()):
            continue
        if fields[0].lstrip().startswith("#"):
            continue
        if names is None:
            names = _header(fields, line, schema, source)
            continue
        if len(fields) != len(names):
            raise CsvError(f"{source}: row {line}: found {len(fields)} fields, expected "
                           f"{len(names)} ({', '.join(names)})")
        rows.append([_number(f, line, n, source) for f, n in zip(fields, names)])
        lines.append(line)
    if names is None:
        raise CsvError(f"{source}: found no header row, expected one naming "
                       f"{', '.join(schema.required)}")
    if len(rows) < schema.min_rows:
        raise CsvError(f"{source}: found {len(rows)} data row(s), expected at least "
                       f"{schema.min_rows}")
    table = np.array(rows, dtype=np.float64)
    return CsvTable(source, {name: table[:, k].copy() for k, name in enumerate(names)}, lines)


def read_csv_file(path, schema: CsvSchema) -> CsvTable:
    """Read the UTF-8 CSV file at ``path`` (a byte-order mark is allowed, as spreadsheets
    write it); OSError if it cannot be opened, CsvError if it is not text."""
    with open(path, "rb") as f:
        data = f.read()
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise CsvError(f"{path}: found bytes that are not UTF-8 (at byte {exc.start}), "
                       "expected a UTF-8 text file") from None
    return read_csv_text(text, schema, str(path))


def _header(fields: list[str], line: int, schema: CsvSchema, source: str) -> list[str]:
    names = [field.strip() for field in fields]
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
