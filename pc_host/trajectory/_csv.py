"""A trajectory recorded in a CSV file, interpolated between its rows."""

from __future__ import annotations

import os

import numpy as np

from pc_host.csv_table import CsvError, CsvSchema, CsvTable, read_csv_file, read_csv_text
from shared.names import POSE_AXES

from ._bounds import bound_problems, expected
from ._sample import TrajectoryError, TrajectorySample, as_times

RATE_COLUMNS = tuple("d" + axis for axis in POSE_AXES)
ACC_COLUMNS = tuple("dd" + axis for axis in POSE_AXES)
# Three rows at least: the second-order finite differences need three points.
SCHEMA = CsvSchema(required=("t", *POSE_AXES), groups=(RATE_COLUMNS, ACC_COLUMNS), min_rows=3)


def _refuse_beyond(table: CsvTable, names: list[str], values: np.ndarray, how: str) -> None:
    """TrajectoryError naming, for each row with a value beyond its physical bound, its
    first such column, the value and the bound (``how`` says where a derived value came
    from), and how many more columns of that row are beyond theirs; one line a row (rows too
    close in time make every derived column of a row nan: one cause, one line)."""
    by_row: dict[int, list[int]] = {}
    for k, col in bound_problems(names, values):
        by_row.setdefault(k, []).append(col)
    lines = []
    for k, cols in sorted(by_row.items()):
        col = cols[0]
        more = (f" (and {len(cols) - 1} more column{'s' if len(cols) > 2 else ''} of this "
                f"row: {', '.join(repr(names[c]) for c in cols[1:])})" if len(cols) > 1
                else "")
        lines.append(f"{table.source}: row {table.lines[k]} (t = "
                     f"{float(table.columns['t'][k])!r} s), column {names[col]!r}: found "
                     f"{float(values[k, col])!r}{how}, expected {expected(names[col])}{more}")
    if lines:
        raise TrajectoryError("\n".join(lines))


class CsvTrajectory:
    """A trajectory read from CSV text (name "csv:<source>").

    Format (that of every ``spm`` CSV input, ``pc_host.csv_table``): a header row naming the
    columns, in any order, then one row per time.
    Required: ``t`` (s, >= 0, strictly increasing) and ``x, y, z, alpha, beta, gamma``
    (m, rad). Optional, all six of a group or none: ``dx .. dgamma`` (m/s, rad/s) and
    ``ddx .. ddgamma`` (m/s^2, rad/s^2). At least 3 rows. Blank lines and lines starting
    with ``#`` are skipped; errors name rows by their 1-based line number in the text.

    Missing derivatives come from ``numpy.gradient(..., edge_order=2)``: central three-point
    differences inside, one-sided three-point ones at the two end rows, second-order accurate
    (error O(h^2) in the row spacing h, for non-uniform spacing too) at every row; inside,
    on uniform rows, the error is about h^2/6 |d3X/dt3|.
    A missing second derivative is the gradient of the (given or computed) first derivative.
    On uniform or smoothly varying spacing it is O(h^2) inside (about h^2/3 |d4X/dt4|, a
    second difference over 2h) but only O(h) on the first two and last two rows; on
    irregular spacing it need not converge at all. Give ``dd*`` columns when that matters.

    ``sample`` interpolates pose, rate and acceleration linearly between rows (exact at the
    rows; the rate is then not the derivative of the interpolated pose). Before the first row
    and after the last it holds that row's pose with zero rate and acceleration.
    ``duration_s`` is the time of the last row.
    """

    def __init__(self, rows: TrajectorySample, source: str):
        self.rows = rows
        self.source = source
        self.name = f"csv:{source}"
        self.duration_s = float(rows.t_s[-1])
        # One (rows, 18) table so that sample() interpolates all columns in one pass.
        self._table = np.hstack([rows.pose, rows.pose_rate, rows.pose_acc])

    @classmethod
    def from_text(cls, text: str, source: str = "<string>") -> CsvTrajectory:
        """Parse CSV ``text``; ``source`` prefixes every error message."""
        try:
            table = read_csv_text(text, SCHEMA, source)
        except CsvError as exc:
            raise TrajectoryError(str(exc)) from exc
        return cls._from_table(table)

    @classmethod
    def from_file(cls, path: str | os.PathLike[str]) -> CsvTrajectory:
        """Read a UTF-8 CSV file (a byte-order mark is allowed); messages name the file."""
        try:
            table = read_csv_file(os.fspath(path), SCHEMA)
        except CsvError as exc:
            raise TrajectoryError(str(exc)) from exc
        except OSError as exc:
            raise TrajectoryError(f"{os.fspath(path)}: cannot read the file: "
                                  f"{exc.strerror or exc}") from exc
        return cls._from_table(table)

    @classmethod
    def _from_table(cls, table: CsvTable) -> CsvTrajectory:
        try:
            table.check_increasing("t")
        except CsvError as exc:
            raise TrajectoryError(str(exc)) from exc
        # The values as given, then the derivatives as computed, against the physical
        # bounds (pc_host.trajectory._bounds) before any maths uses them.
        given = [name for name in ("t", *POSE_AXES, *RATE_COLUMNS, *ACC_COLUMNS)
                 if name in table.columns]
        _refuse_beyond(table, given, table.stack(given), "")
        t = table.columns["t"]
        pose = table.stack(POSE_AXES)
        with np.errstate(all="ignore"):  # rows too close give inf, reported just below
            if table.has(RATE_COLUMNS):
                rate = table.stack(RATE_COLUMNS)
            else:
                rate = np.gradient(pose, t, axis=0, edge_order=2)
            if table.has(ACC_COLUMNS):
                acc = table.stack(ACC_COLUMNS)
            else:
                acc = np.gradient(rate, t, axis=0, edge_order=2)
        derived = [(names, values) for names, values in ((RATE_COLUMNS, rate), (ACC_COLUMNS, acc))
                   if not table.has(names)]
        if derived:
            _refuse_beyond(table, [n for names, _ in derived for n in names],
                           np.hstack([values for _, values in derived]),
                           " from the finite differences of the rows around it (rows too "
                           "close in time for the change between them, or give the "
                           "dx..ddgamma columns)")
        return cls(TrajectorySample(t_s=t, pose=pose, pose_rate=rate, pose_acc=acc),
                   table.source)

    # Linear between rows: the rows themselves resolve the motion.
    highest_frequency_hz = 0.0

    def feature_times(self) -> np.ndarray:
        """(rows,) the rows' times, s: a check sees every row whatever its grid's rate."""
        return self.rows.t_s

    def sample(self, t_s: np.ndarray | float) -> TrajectorySample:
        """Pose, rate and acceleration at the times ``t_s`` (s; scalar or (N,))."""
        t = as_times(t_s)
        rows_t = self.rows.t_s
        # Segment k spans rows k and k + 1; the last row falls in the last segment at
        # weight 1, so every row is returned exactly.
        k = np.clip(np.searchsorted(rows_t, t, side="right") - 1, 0, rows_t.size - 2)
        weight = np.clip((t - rows_t[k]) / (rows_t[k + 1] - rows_t[k]), 0.0, 1.0)[:, None]
        values = (1.0 - weight) * self._table[k] + weight * self._table[k + 1]
        values[(t < rows_t[0]) | (t > rows_t[-1]), 6:] = 0.0
        return TrajectorySample(
            t_s=t, pose=values[:, :6], pose_rate=values[:, 6:12], pose_acc=values[:, 12:]
        )

    def __repr__(self) -> str:
        return f"CsvTrajectory(source={self.source!r}, rows={len(self.rows)})"
