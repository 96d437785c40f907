"""CSV trajectories: round trip, given derivatives, interpolation and every kind of bad file."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pc_host.trajectory import (
    CsvTrajectory,
    PaperSmoothTrajectory,
    Trajectory,
    TrajectoryError,
    sample_uniform,
)

POSE = ("x", "y", "z", "alpha", "beta", "gamma")
HEADER = "t," + ",".join(POSE)


def to_csv(columns: dict[str, np.ndarray]) -> str:
    """CSV text with ``repr`` numbers, so that the file holds exactly the float64 values."""
    names = list(columns)
    lines = [",".join(names)]
    lines += [",".join(repr(float(v)) for v in row) for row in zip(*columns.values())]
    return "\n".join(lines) + "\n"


def pose_columns(t: np.ndarray, pose: np.ndarray) -> dict[str, np.ndarray]:
    return {"t": t, **{name: pose[:, k] for k, name in enumerate(POSE)}}


def test_round_trip_of_paper_smooth_at_1khz_matches_the_analytic_derivatives(tmp_path):
    analytic = sample_uniform(PaperSmoothTrajectory(), 1000.0)
    path = tmp_path / "paper_smooth.csv"
    path.write_text(to_csv(pose_columns(analytic.t_s, analytic.pose)))
    traj = CsvTrajectory.from_file(path)
    assert isinstance(traj, Trajectory) and traj.duration_s == 13.0
    got = traj.sample(analytic.t_s)
    assert np.array_equal(got.pose, analytic.pose)  # repr round-trips float64 exactly

    # Tolerances from the schemes' error terms with h = 1 ms and the bounds on eq. (10)'s
    # derivatives (|X'''| < 2500, |X''''| < 3.5e5, see test_trajectory.py):
    # - rate, three-point central difference: h^2/6 |X'''| < 4.2e-4 m/s (the file starts
    #   and ends at rest, so the one-sided end rows are exact);
    # - acc, gradient of the gradient = second difference over 2h: h^2/3 |X''''| < 0.117,
    #   plus, within 2 rows of the four blend knots where X''' jumps by up to
    #   480 s^-3 * 0.09 = 43 (w''' times |f|), about h * 43 = 0.043 m/s^2.
    # A first-order scheme would miss by h/2 |X''| ~ 7e-3 m/s and h/2 |X'''| ~ 1 m/s^2.
    h = 1e-3
    rate_tol = h * h / 6 * 2500.0
    acc_tol = h * h / 3 * 3.5e5 + h * 43.0
    rate_err = np.abs(got.pose_rate - analytic.pose_rate).max()
    acc_err = np.abs(got.pose_acc - analytic.pose_acc).max()
    assert rate_err < rate_tol, (rate_err, rate_tol)
    assert acc_err < acc_tol, (acc_err, acc_tol)


def test_given_derivative_columns_are_used_exactly_in_any_column_order():
    rng = np.random.default_rng(7)
    t = np.array([0.0, 0.4, 0.5, 1.25])
    pose, rate, acc = (rng.normal(size=(4, 6)) for _ in range(3))
    columns = {
        **{"d" + n: rate[:, k] for k, n in enumerate(POSE)},
        **pose_columns(t, pose),
        **{"dd" + n: acc[:, k] for k, n in enumerate(POSE)},
    }
    names = list(columns)
    rng.shuffle(names)
    traj = CsvTrajectory.from_text(to_csv({n: columns[n] for n in names}))
    rows = traj.sample(t)
    assert np.array_equal(rows.pose, pose)
    assert np.array_equal(rows.pose_rate, rate)  # not the gradient of the random pose
    assert np.array_equal(rows.pose_acc, acc)


def test_given_rate_without_acc_takes_the_gradient_of_the_given_rate():
    t = np.array([0.0, 1.0, 2.0, 3.0])
    rate = np.outer(t**2, np.ones(6))  # second-order differences are exact for quadratics
    columns = {**pose_columns(t, np.zeros((4, 6))), **{"d" + n: rate[:, 0] for n in POSE}}
    traj = CsvTrajectory.from_text(to_csv(columns))
    np.testing.assert_allclose(traj.rows.pose_acc, np.outer(2 * t, np.ones(6)), atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(0.01, 1.0), min_size=2, max_size=30))
def test_finite_differences_are_exact_for_quadratics_on_any_spacing(steps):
    t = np.concatenate([[0.0], np.cumsum(steps)])
    scale = 1e-3 * np.arange(1, 7) / 6.0    # within the physical bounds (a turn, 100 m)
    pose = np.outer(3.0 * t**2 - t + 0.5, scale)
    traj = CsvTrajectory.from_text(to_csv(pose_columns(t, pose)))
    np.testing.assert_allclose(traj.rows.pose_rate, np.outer(6.0 * t - 1.0, scale), atol=1e-11)
    np.testing.assert_allclose(traj.rows.pose_acc, np.full((t.size, 6), 6.0) * scale, atol=1e-9)


def test_sample_interpolates_linearly_and_holds_at_rest_outside_the_rows():
    t = np.array([1.0, 2.0, 4.0])
    pose = np.outer([0.0, 1.0, 5.0], np.ones(6))
    traj = CsvTrajectory.from_text(to_csv(pose_columns(t, pose)))
    mid = traj.sample(np.array([1.5, 3.0]))
    np.testing.assert_allclose(mid.pose[:, 0], [0.5, 3.0])
    row_rate = traj.rows.pose_rate[:, 0]
    np.testing.assert_allclose(mid.pose_rate[:, 0], 0.5 * (row_rate[:-1] + row_rate[1:]))
    outside = traj.sample(np.array([0.0, 5.0]))
    np.testing.assert_array_equal(outside.pose[:, 0], [0.0, 5.0])
    assert not outside.pose_rate.any() and not outside.pose_acc.any()
    assert traj.duration_s == 4.0 and traj.name == "csv:<string>"


def test_comments_and_blank_lines_are_skipped_but_counted_in_row_numbers():
    lines = ["# recorded run", "", "t, x, y, z, alpha, beta, gamma", "0,0,0,0,0,0,0", ""]
    text = "\n".join([*lines, "1,1,0,0,0,0,0", "2,x2,0,0,0,0,0"]) + "\n"
    expected = r"^<string>: row 7, column 'x': found 'x2', expected a number$"
    with pytest.raises(TrajectoryError, match=expected):
        CsvTrajectory.from_text(text)


GOOD_ROWS = ["0,0,0,0,0,0,0", "0.1,0,0,0,0,0,0", "0.2,0,0,0,0,0,0"]  # lines 2-4
UNKNOWN = r"found unknown column\(s\) \['speed'\], expected only t, x, y, z, alpha, beta, gamma, dx"
PARTIAL = r"\['dx', 'dy'\] without \['dz', 'dalpha', 'dbeta', 'dgamma'\], expected all of"


@pytest.mark.parametrize(
    ("lines", "message"),
    [
        (
            [HEADER, *GOOD_ROWS, "0.3,0,0,0,0,0,0", "0.4,0,0,0,0,0,0", "0.5,abc,0,0,0,0,0"],
            r"^run\.csv: row 7, column 'x': found 'abc', expected a number$",
        ),
        ([HEADER, *GOOD_ROWS, "0.3,0,,0,0,0,0"], r"row 5, column 'y': found '', expected a number"),
        ([HEADER, *GOOD_ROWS, "0.3,0,0,nan,0,0,0"], r"row 5, column 'z': found 'nan', expected a finite"),
        ([HEADER, *GOOD_ROWS, "0.3,0,0,0,0,-inf,0"], r"row 5, column 'beta': found '-inf'"),
        ([HEADER, *GOOD_ROWS, "0.15,0,0,0,0,0,0"], r"row 5, column 't': found 0.15, expected a time after 0.2 s of row 4"),
        ([HEADER, *GOOD_ROWS, "0.2,0,0,0,0,0,0"], r"row 5, column 't': found 0.2, expected a time after 0.2 s of row 4"),
        ([HEADER, "-0.1,0,0,0,0,0,0", *GOOD_ROWS], r"row 2, column 't': found -0.1, expected a time >= 0 s"),
        (["t,x,y,z,beta,gamma", "0,0,0,0,0,0"], r"row 1: missing column\(s\) \['alpha'\]"),
        ([HEADER + ",speed", *GOOD_ROWS], r"row 1: " + UNKNOWN),
        ([HEADER + ",x", *GOOD_ROWS], r"row 1: found column\(s\) \['x'\] more than once"),
        ([HEADER + ",dx,dy", *GOOD_ROWS], r"row 1: found column\(s\) " + PARTIAL),
        ([HEADER + ",ddgamma", *GOOD_ROWS], r"row 1: found column\(s\) \['ddgamma'\] without \['ddx', "),
        ([HEADER, *GOOD_ROWS[:2]], r"found 2 data row\(s\), expected at least 3"),
        ([HEADER, *GOOD_ROWS, "0.3,0,0,0,0,0"], r"row 5: found 6 fields, expected 7"),
        (["# only a comment"], r"found no header row, expected one naming t, x, y, z, alpha, beta, gamma"),
    ],
)
def test_bad_csv_says_where_what_was_found_and_what_was_expected(lines, message):
    with pytest.raises(TrajectoryError, match=message):
        CsvTrajectory.from_text("\n".join(lines) + "\n", source="run.csv")


def test_bad_file_errors_name_the_file(tmp_path):
    path = tmp_path / "short.csv"
    path.write_text(HEADER + "\n" + GOOD_ROWS[0] + "\n")
    with pytest.raises(TrajectoryError, match=r"short\.csv: found 1 data row\(s\)"):
        CsvTrajectory.from_file(path)
    with pytest.raises(TrajectoryError, match=r"missing\.csv: cannot read the file"):
        CsvTrajectory.from_file(tmp_path / "missing.csv")
