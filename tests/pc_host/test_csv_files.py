"""CSV files in chunks: the same table and the same messages whatever the chunk size; outputs
that appear only when complete and never overwrite an input."""

from __future__ import annotations

import os

import numpy as np
import pytest

import pc_host.csv_table._read as reader
from pc_host.cli import main
from pc_host.csv_table import CsvError, CsvSchema, read_csv_file, read_csv_text, write_csv_file

SCHEMA = CsvSchema(required=("t", "a", "b"))


def _text(n: int, extra: dict[int, str] | None = None) -> str:
    """A header and n rows t,a,b with comments and blank lines among them; ``extra`` replaces
    data row k (0-based) by its text."""
    lines = ["# a comment", "t,a,b"]
    for k in range(n):
        if k % 7 == 3:
            lines.append("")
        if k % 11 == 5:
            lines.append("  # another")
        lines.append((extra or {}).get(k, f"{k * 0.001!r},{k * 1.5!r},{-k / 3!r}"))
    return "\r\n".join(lines) + "\r\n"


@pytest.fixture(params=[17, 64, 1 << 22], ids=["17B", "64B", "4MiB"])
def chunk(request, monkeypatch):
    monkeypatch.setattr(reader, "_CHUNK_BYTES", request.param)
    return request.param


def test_any_chunk_size_reads_the_same_table_and_line_numbers(chunk, tmp_path):
    path = tmp_path / "t.csv"
    path.write_bytes(b"\xef\xbb\xbf" + _text(300).encode())
    table = read_csv_file(path, SCHEMA)
    k = np.arange(300)
    assert np.array_equal(table.columns["t"], k * 0.001)
    assert np.array_equal(table.columns["b"], -k / 3)          # exact: repr round-trips
    text_lines = path.read_bytes()[3:].decode().split("\r\n")
    for row in (0, 3, 5, 150, 299):
        assert text_lines[table.lines[row] - 1].startswith(repr(row * 0.001) + ",")


@pytest.mark.parametrize("row, text, message", [
    (250, "0.25,abc,1", "row {line}, column 'a': found 'abc', expected a number"),
    (250, "0.25,1", "row {line}: found 2 fields, expected 3 (t, a, b)"),
    (250, "0.25,1,inf", "row {line}, column 'b': found 'inf', expected a finite number"),
    (250, "0.25,1e400,1", "row {line}, column 'a': found '1e400', expected a finite number"),
    (250, "0.25, ,1", "row {line}, column 'a': found '', expected a number"),
])
def test_a_bad_row_in_a_late_chunk_is_named_by_its_line(chunk, row, text, message):
    source = _text(300, {row: text})
    line = 1 + source.split("\r\n").index(text)
    with pytest.raises(CsvError, match="^x.csv: " + message.format(line=line).replace("(", r"\(")
                       .replace(")", r"\)")):
        read_csv_text(source, SCHEMA, "x.csv")


def test_what_the_fast_parser_refuses_but_python_reads_is_kept(chunk):
    table = read_csv_text('t,a,b\n0,"1.5",1_000\n0.1, 2 ,3\n', SCHEMA)
    assert table.columns["a"].tolist() == [1.5, 2.0]
    assert table.columns["b"].tolist() == [1000.0, 3.0]


def test_bytes_that_are_not_utf8_are_named_by_their_offset_in_the_file(chunk, tmp_path):
    path = tmp_path / "t.csv"
    good = _text(100).encode()
    path.write_bytes(good + b"0.5,\xff,1\n")
    with pytest.raises(CsvError, match=f"at byte {len(good) + 4}\\), expected a UTF-8"):
        read_csv_file(path, SCHEMA)


def test_the_row_cap_is_stated():
    with pytest.raises(CsvError, match="found more than 10 data rows, expected at most 10"):
        read_csv_text(_text(11), SCHEMA, max_rows=10)
    assert len(read_csv_text(_text(10), SCHEMA, max_rows=10).lines) == 10


def test_an_output_naming_the_input_is_refused_and_the_input_kept(tmp_path):
    legs = tmp_path / "legs.csv"
    legs.write_text("t,l1,l2,l3,l4,l5,l6\n0,0.6,0.6,0.6,0.6,0.6,0.6\n")
    before = legs.read_bytes()
    os.symlink(legs, tmp_path / "alias.csv")
    for out in (legs, tmp_path / "alias.csv", tmp_path / "." / "legs.csv"):
        assert main(["fk", str(legs), "-o", str(out)]) == 2
        assert legs.read_bytes() == before
    traj = tmp_path / "traj.csv"
    traj.write_text("t,x,y,z,alpha,beta,gamma\n0,0,0,0,0,0,0\n1,0,0,0,0,0,0\n2,0,0,0,0,0,0\n")
    kept = traj.read_bytes()
    for command in ("ik", "dynamics"):
        assert main([command, str(traj), "-o", str(traj)]) == 2
        assert traj.read_bytes() == kept
    assert sorted(p.name for p in tmp_path.iterdir()) == ["alias.csv", "legs.csv", "traj.csv"]


class _Boom:
    """A column that fails after some rows have been formatted (a disk that fills up)."""

    def __init__(self, n: int, fail_at: int):
        self.n, self.fail_at = n, fail_at

    def __len__(self):
        return self.n

    def __getitem__(self, item):
        if item.start >= self.fail_at:
            raise OSError(28, "No space left on device")
        return np.zeros(min(item.stop, self.n) - item.start)


def test_an_interrupted_write_leaves_neither_a_partial_file_nor_its_temporary(tmp_path):
    out = tmp_path / "out.csv"
    n = 3 * (1 << 16)
    with pytest.raises(OSError, match="No space left"):
        write_csv_file(out, ["a"], [_Boom(n, fail_at=1 << 16)])
    assert list(tmp_path.iterdir()) == []
    out.write_text("old\n")
    with pytest.raises(OSError):
        write_csv_file(out, ["a"], [_Boom(n, fail_at=1 << 16)])
    assert out.read_text() == "old\n" and list(tmp_path.iterdir()) == [out]


def test_a_written_file_has_the_mode_open_would_give(tmp_path):
    old = os.umask(0o027)
    try:
        write_csv_file(tmp_path / "new.csv", ["a"], [np.arange(3.0)])
    finally:
        os.umask(old)
    assert (tmp_path / "new.csv").stat().st_mode & 0o777 == 0o640
    assert (tmp_path / "new.csv").read_text() == "a\n0\n1\n2\n"
