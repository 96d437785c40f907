"""Fuzz: generated bad CSV inputs (random bytes, wrong or repeated columns, non-numbers, short
or long rows, bad times) give one clear CsvError through read_csv_text/read_csv_file, and
exit 2 with one message line and no traceback through ``spm fk``. Bounded: small
max_examples, small inputs (huge files are the benchmarks')."""

from __future__ import annotations

import contextlib
import io
import tempfile
from pathlib import Path

from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from pc_host.cli import main
from pc_host.cli._kinematics_cmd import LEG_SCHEMA
from pc_host.csv_table import CsvError, read_csv_file, read_csv_text

COLUMNS = list(LEG_SCHEMA.required)                 # t, l1..l6
GOOD_ROW = ["0", *["0.61"] * 6]
FUZZ = settings(max_examples=40, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow])

NOT_A_NUMBER = st.sampled_from(["x", "", "0x1p3", "1e", "--1", "nan", "inf", "-inf",
                                "1 2", "'1'", "1e999", "\x00"])


def _row(fields) -> str:
    return ",".join(fields)


@st.composite
def bad_tables(draw) -> str:
    """A legs table with exactly one thing wrong with it."""
    rows = [[f"{0.001 * i:g}", *GOOD_ROW[1:]] for i in range(draw(st.integers(1, 4)))]
    header = list(COLUMNS)
    kind = draw(st.sampled_from(["value", "unknown column", "missing column", "repeated column",
                                 "short row", "long row", "time order", "negative time",
                                 "no header", "only a header"]))
    if kind == "value":
        r, c = draw(st.integers(0, len(rows) - 1)), draw(st.integers(0, len(header) - 1))
        rows[r][c] = draw(NOT_A_NUMBER)
    elif kind == "unknown column":
        header.append(draw(st.sampled_from(["l7", "T", "x", "ld1 ", "colour"])))
        assume(header[-1].strip() not in COLUMNS)
        rows = [row + ["0"] for row in rows]
    elif kind == "missing column":
        k = draw(st.integers(0, len(header) - 1))
        header.pop(k)
        rows = [row[:k] + row[k + 1:] for row in rows]
    elif kind == "repeated column":
        header.append(draw(st.sampled_from(COLUMNS)))
        rows = [row + ["0"] for row in rows]
    elif kind in ("short row", "long row"):
        r = draw(st.integers(0, len(rows) - 1))
        rows[r] = rows[r][:-1] if kind == "short row" else rows[r] + ["0"]
    elif kind == "time order":
        assume(len(rows) >= 2)
        rows[-1][0] = rows[-2][0]
    elif kind == "negative time":
        rows[0][0] = "-0.001"
    elif kind == "no header":
        header = None
    else:
        rows = []
    lines = ([] if header is None else [_row(header)]) + [_row(row) for row in rows]
    return "\n".join(lines) + draw(st.sampled_from(["", "\n", "\r\n"]))


def one_error(call) -> str:
    try:
        call()
    except CsvError as exc:
        message = str(exc)
        assert message and "\n" not in message, message
        return message
    raise AssertionError("a bad table was accepted")


@FUZZ
@given(bad_tables())
def test_a_bad_table_is_one_csv_error(text):
    message = one_error(lambda: read_csv_text(text, LEG_SCHEMA, "legs.csv").check_increasing())
    assert message.startswith("legs.csv: ") and "expected" in message


@FUZZ
@given(st.integers(0, 2), st.integers(0, len(COLUMNS) - 1), NOT_A_NUMBER)
def test_a_non_number_is_one_csv_error_naming_row_and_column(row, column, field):
    rows = [[f"{0.001 * i:g}", *GOOD_ROW[1:]] for i in range(3)]
    rows[row][column] = field
    text = "\n".join([_row(COLUMNS), *map(_row, rows)])
    message = one_error(lambda: read_csv_text(text, LEG_SCHEMA, "legs.csv").check_increasing())
    assert message.startswith(f"legs.csv: row {row + 2}, column {COLUMNS[column]!r}: found ")
    assert "expected a" in message and "number" in message


@FUZZ
@given(st.binary(max_size=200))
def test_random_bytes_are_one_csv_error_or_a_table(data):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "legs.csv"
        path.write_bytes(data)
        try:
            table = read_csv_file(path, LEG_SCHEMA)
            table.check_increasing()
        except CsvError as exc:
            assert str(exc).startswith(f"{path}: ") and "\n" not in str(exc)
        else:                       # random bytes that happen to be a legs table
            assert table.has(COLUMNS)


@FUZZ
@given(st.one_of(bad_tables().map(str.encode), st.binary(max_size=120)))
def test_spm_fk_exits_2_with_one_line(data):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "legs.csv"
        path.write_bytes(data)
        try:
            read_csv_file(path, LEG_SCHEMA).check_increasing()
        except CsvError:
            pass
        else:
            assume(False)           # a valid table: not this test's case
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            code = main(["fk", str(path), "-o", str(Path(tmp) / "poses.csv")])
        lines = err.getvalue().splitlines()
        assert code == 2, err.getvalue()
        assert len(lines) == 1 and lines[0].startswith(f"spm fk: {path}: "), lines
        assert "Traceback" not in err.getvalue()
