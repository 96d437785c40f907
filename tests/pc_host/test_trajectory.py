"""Analytic trajectories, uniform sampling and trajectory specs (pc_host.trajectory)."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from pc_host.trajectory import (
    CsvTrajectory,
    MinimumJerkMove,
    PaperSmoothTrajectory,
    PaperTrajectory,
    Trajectory,
    TrajectoryError,
    TrajectorySample,
    load_trajectory,
    sample_uniform,
    uniform_grid,
)

EPS = np.finfo(np.float64).eps

# Bounds on the 3rd and 4th time derivatives of eq. (10), used for finite-difference error
# bounds. The z chirp dominates: a = 0.02/(1 + 2t) and phi' = 2 pi (0.1 + 22t)/12.5 give
# a phi'^3 = 1871 m/s^3 and a phi'^4 = 2.48e5 m/s^4 at t = 12 s (lower-order terms add < 1%).
# The blends of paper-smooth add w''' f, 3 w'' f', 3 w' f'' (< 200 m/s^3 together) and
# 4 w' f''' + 6 w'' f'' + ... (< 3.2e4 m/s^4), so one pair of bounds covers both.
PAPER_JERK_BOUND = 2500.0  # m/s^3 (and rad/s^3: the angles stay below 14)
PAPER_SNAP_BOUND = 3.5e5  # m/s^4
BLEND_KNOTS_S = (0.2, 0.7, 11.5, 12.0)


def central_difference_errors(traj, t, h, jerk_bound, snap_bound):
    """Central differences of pose and rate against the analytic rate and acc.

    Returns ``(rate_err, acc_err, rate_tol, acc_tol)``: the truncation error of a central
    difference is at most h^2/6 sup|f'''|; rounding adds about eps |f| / h.
    """
    tp, tm = t + h, t - h
    step = (tp - tm)[:, None]  # the step actually taken, so that t +- h rounding cancels
    mid, plus, minus = traj.sample(t), traj.sample(tp), traj.sample(tm)
    rate_fd = (plus.pose - minus.pose) / step
    acc_fd = (plus.pose_rate - minus.pose_rate) / step
    rate_tol = h * h / 6.0 * jerk_bound + 8 * EPS * np.abs(mid.pose).max() / h
    acc_tol = h * h / 6.0 * snap_bound + 8 * EPS * np.abs(mid.pose_rate).max() / h
    return (
        np.abs(rate_fd - mid.pose_rate).max(),
        np.abs(acc_fd - mid.pose_acc).max(),
        rate_tol,
        acc_tol,
    )


# ---------------------------------------------------------------- the paper's eq. (10)


def test_paper_values_at_hand_computed_times():
    paper = PaperTrajectory()
    deg = math.pi / 180.0
    # t = 1 s: 0.03 cos(0.54 pi), 0.03 sin(0.56 pi), 0.02/3 sin(2 pi 11.1/12.5),
    # 4 sin(0.86 pi) deg, 5 sin(0.74 pi) deg.
    # t = 6 s: the same with t = 6 (z: 0.02/13 sin(2 pi 6 (66.1)/12.5)).
    expected = {  # x, y, z in m; alpha, beta, gamma in deg
        1.0: [-3.7599970e-03, 2.9468618e-02, -4.3137064e-03, 0.0, 1.7031172, 3.6448431],
        6.0: [-2.1869059e-02, -2.7144812e-02, -1.5237868e-03, 0.0, -1.9270147, 4.9114363],
        12.0: [1.8837156e-03, 2.3115397e-02, -7.3219294e-04, 0.0, 3.3773117, 1.8406228],
    }
    expected_si = np.array(list(expected.values())) * [1, 1, 1, deg, deg, deg]
    got = paper.sample(np.array(list(expected)))
    np.testing.assert_allclose(got.pose, expected_si, rtol=1e-6, atol=1e-12)
    # x' = -0.03 (0.54 pi) sin(0.54 pi t) at t = 1 s
    assert got.pose_rate[0, 0] == pytest.approx(-0.03 * 0.54 * math.pi * math.sin(0.54 * math.pi))


def test_paper_steps_at_both_ends_of_its_window():
    paper = PaperTrajectory()
    before, on, last, after = paper.sample([0.2 - 1e-9, 0.2, 12.0, 12.0 + 1e-9]).pose
    assert np.array_equal(before, np.zeros(6)) and np.array_equal(after, np.zeros(6))
    # x jumps by 0.03 cos(0.108 pi) = 28.29 mm, y by 0.03 sin(0.112 pi) = 10.34 mm,
    # beta by 4 sin(0.172 pi) = 2.058 deg, gamma by 5 sin(0.148 pi) = 2.242 deg.
    assert on[0] == pytest.approx(0.0282897, rel=1e-5)
    assert on[1] == pytest.approx(0.0103393, rel=1e-5)
    assert on[2] == pytest.approx(0.00327381, rel=1e-5)
    assert math.degrees(on[4]) == pytest.approx(2.0577581, rel=1e-6)
    assert math.degrees(on[5]) == pytest.approx(2.2419161, rel=1e-6)
    assert last[1] == pytest.approx(0.0231154, rel=1e-5)  # the return step of y at 12 s


def test_paper_derivatives_are_zero_outside_and_analytic_inside_the_window():
    paper = PaperTrajectory()
    outside = paper.sample(np.array([0.0, 0.1, 0.2 - 1e-9, 12.0 + 1e-9, 12.5, 13.0]))
    assert not outside.pose_rate.any() and not outside.pose_acc.any()
    at_on = paper.sample(0.2)
    omega_x = 0.54 * math.pi
    assert at_on.pose_rate[0, 0] == pytest.approx(-0.03 * omega_x * math.sin(0.108 * math.pi))
    assert at_on.pose_acc[0, 0] == pytest.approx(-0.03 * omega_x**2 * math.cos(0.108 * math.pi))


def test_paper_analytic_derivatives_match_central_differences():
    h = 1e-5
    t = np.linspace(0.2 + 4 * h, 12.0 - 4 * h, 4001)  # away from the steps
    rate_err, acc_err, rate_tol, acc_tol = central_difference_errors(
        PaperTrajectory(), t, h, PAPER_JERK_BOUND, PAPER_SNAP_BOUND
    )
    assert rate_err < rate_tol, (rate_err, rate_tol)
    assert acc_err < acc_tol, (acc_err, acc_tol)


def test_paper_duration_is_a_parameter():
    assert PaperTrajectory().duration_s == 13.0
    assert PaperTrajectory(duration_s=15.0).duration_s == 15.0
    with pytest.raises(TrajectoryError, match="duration_s"):
        PaperTrajectory(duration_s=0.0)


# ---------------------------------------------------------------- paper-smooth


def test_paper_smooth_analytic_derivatives_match_central_differences():
    h = 1e-5
    t = np.linspace(0.0, 13.0, 6001)
    # Keep the stencils off the blend knots, where the 3rd derivative jumps.
    t = t[np.min(np.abs(t[:, None] - np.array(BLEND_KNOTS_S)), axis=1) > 2 * h]
    rate_err, acc_err, rate_tol, acc_tol = central_difference_errors(
        PaperSmoothTrajectory(), t, h, PAPER_JERK_BOUND, PAPER_SNAP_BOUND
    )
    assert rate_err < rate_tol, (rate_err, rate_tol)
    assert acc_err < acc_tol, (acc_err, acc_tol)


@pytest.mark.parametrize("knot_s", BLEND_KNOTS_S)
def test_paper_smooth_is_continuous_across_the_blend_knots(knot_s):
    eps_s = 1e-9
    s = PaperSmoothTrajectory().sample([knot_s - eps_s, knot_s + eps_s])
    pose_jump, rate_jump, acc_jump = (
        np.abs(np.diff(a, axis=0)).max() for a in (s.pose, s.pose_rate, s.pose_acc)
    )
    # Across 2 eps a C2 signal moves at most 2 eps times the sup of its next derivative:
    # |rate| < 0.35, |acc| < 14.1 (see the FD test's bounds), |jerk| < PAPER_JERK_BOUND.
    assert pose_jump < 2 * eps_s * 0.35
    assert rate_jump < 2 * eps_s * 14.1
    assert acc_jump < 2 * eps_s * PAPER_JERK_BOUND


def test_paper_smooth_equals_paper_between_the_blends():
    t = np.linspace(0.7, 11.5, 5001)[1:-1]
    smooth, paper = PaperSmoothTrajectory().sample(t), PaperTrajectory().sample(t)
    assert np.array_equal(smooth.pose, paper.pose)
    assert np.array_equal(smooth.pose_rate, paper.pose_rate)
    assert np.array_equal(smooth.pose_acc, paper.pose_acc)
    ends = [PaperSmoothTrajectory().sample([0.7, 11.5]), PaperTrajectory().sample([0.7, 11.5])]
    np.testing.assert_allclose(ends[0].pose_acc, ends[1].pose_acc, atol=1e-12)


def test_paper_smooth_is_at_rest_outside_the_window():
    s = PaperSmoothTrajectory().sample(np.array([-1.0, 0.0, 0.2, 12.0, 12.5, 13.0]))
    assert not s.pose.any() and not s.pose_rate.any() and not s.pose_acc.any()


def test_paper_smooth_blend_length_is_a_parameter():
    t = np.array([0.9, 1.3])  # the 1 s blend ends at 1.2 s
    long_blend = PaperSmoothTrajectory(blend_s=1.0).sample(t).pose
    paper = PaperTrajectory().sample(t).pose
    assert not np.allclose(long_blend[0], paper[0])
    assert np.array_equal(long_blend[1], paper[1])
    with pytest.raises(TrajectoryError, match="blend_s"):
        PaperSmoothTrajectory(blend_s=6.0)


# ---------------------------------------------------------------- minimum-jerk move

poses = st.lists(st.floats(-0.1, 0.1, allow_subnormal=False), min_size=6, max_size=6).map(np.array)


@settings(max_examples=60, deadline=None)
@given(
    start=poses,
    end=poses,
    move_s=st.floats(0.05, 5.0),
    start_s=st.floats(0.0, 2.0),
    hold_s=st.floats(0.0, 2.0),
)
def test_min_jerk_boundary_conditions(start, end, move_s, start_s, hold_s):
    move = MinimumJerkMove(start, end, move_s, start_s=start_s, hold_after_s=hold_s)
    assert move.duration_s == pytest.approx(start_s + move_s + hold_s)
    t = np.array([start_s - 0.1, start_s, start_s + move_s, move.duration_s + 0.1])
    s = move.sample(t)
    assert np.array_equal(s.pose[:2], [start, start])
    assert np.array_equal(s.pose[2:], [end, end])
    assert not s.pose_rate.any() and not s.pose_acc.any()


def test_min_jerk_peaks_match_the_analytic_factors():
    start = np.array([0.01, -0.02, 0.0, 0.0, 0.05, -0.1])
    end = np.array([0.03, 0.01, 0.0, 0.02, -0.05, 0.1])
    move = MinimumJerkMove(start, end, 0.8, start_s=0.3)
    d = np.abs(end - start)
    np.testing.assert_allclose(move.peak_rate(), 1.875 * d / 0.8, rtol=1e-12)
    np.testing.assert_allclose(move.peak_acc(), 5.7735027 * d / 0.8**2, rtol=1e-7)
    dense = move.sample(np.linspace(0.0, move.duration_s, 200_001))
    np.testing.assert_allclose(np.abs(dense.pose_rate).max(axis=0), move.peak_rate(), rtol=1e-9)
    np.testing.assert_allclose(np.abs(dense.pose_acc).max(axis=0), move.peak_acc(), rtol=1e-6)
    mid = move.sample(0.3 + 0.4)
    np.testing.assert_allclose(mid.pose[0], 0.5 * (start + end), rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(np.abs(mid.pose_rate[0]), move.peak_rate(), rtol=1e-12)


def test_min_jerk_analytic_derivatives_match_central_differences():
    d = np.array([0.05, -0.03, 0.02, 0.1, -0.2, 0.3])
    move_s, h = 0.5, 1e-5
    move = MinimumJerkMove(np.zeros(6), d, move_s, start_s=0.2, hold_after_s=0.2)
    t = np.linspace(0.2 + 2 * h, 0.7 - 2 * h, 2001)
    # sup|s'''| = 60 and sup|s''''| = 360 on [0, 1], scaled by |D| / T^3 and |D| / T^4.
    jerk = 60.0 * np.abs(d).max() / move_s**3
    snap = 360.0 * np.abs(d).max() / move_s**4
    rate_err, acc_err, rate_tol, acc_tol = central_difference_errors(move, t, h, jerk, snap)
    assert rate_err < rate_tol, (rate_err, rate_tol)
    assert acc_err < acc_tol, (acc_err, acc_tol)


def test_min_jerk_rejects_bad_arguments_and_keeps_its_poses():
    start = np.zeros(6)
    move = MinimumJerkMove(start, np.ones(6) * 0.01, 1.0)
    start[0] = 5.0  # the caller's array is copied
    assert move.start_pose[0] == 0.0
    with pytest.raises(ValueError):
        move.start_pose[0] = 1.0
    with pytest.raises(TrajectoryError, match="end_pose.*6 finite"):
        MinimumJerkMove(np.zeros(6), np.zeros(5), 1.0)
    with pytest.raises(TrajectoryError, match="duration_s"):
        MinimumJerkMove(np.zeros(6), np.zeros(6), 0.0)
    with pytest.raises(TrajectoryError, match="hold_after_s"):
        MinimumJerkMove(np.zeros(6), np.zeros(6), 1.0, hold_after_s=-1.0)


# ---------------------------------------------------------------- sample and protocol


@pytest.mark.parametrize(
    "traj",
    [PaperTrajectory(), PaperSmoothTrajectory(), MinimumJerkMove(np.zeros(6), np.ones(6), 1.0)],
    ids=lambda traj: traj.name,
)
def test_every_trajectory_follows_the_protocol(traj):
    assert isinstance(traj, Trajectory)
    one = traj.sample(0.5)
    assert one.t_s.shape == (1,) and one.pose.shape == (1, 6)
    many = traj.sample(np.array([0.1, 0.5, 0.9]))
    assert many.pose_rate.shape == (3, 6) and many.pose_acc.dtype == np.float64
    np.testing.assert_array_equal(many.pose[1], one.pose[0])
    with pytest.raises(TrajectoryError, match="shape"):
        traj.sample(np.zeros((2, 2)))
    with pytest.raises(TrajectoryError, match="NaN"):
        traj.sample(np.nan)


def test_sample_rejects_inconsistent_shapes():
    expected = r"pose_rate: found shape \(2, 5\), expected \(2, 6\)"
    with pytest.raises(TrajectoryError, match=expected):
        TrajectorySample(np.zeros(2), np.zeros((2, 6)), np.zeros((2, 5)), np.zeros((2, 6)))


@pytest.mark.parametrize(
    ("duration_s", "rate_hz", "count"),
    [(13.0, 1000.0, 13001), (0.29, 100.0, 30), (1.0, 3.0, 4)],
)
def test_sample_uniform_times_are_index_over_rate_up_to_the_duration(duration_s, rate_hz, count):
    traj = PaperTrajectory(duration_s=duration_s)
    s = sample_uniform(traj, rate_hz)
    assert len(s) == count
    assert np.array_equal(s.t_s, np.arange(count) / rate_hz)
    with pytest.raises(TrajectoryError, match="rate_hz"):
        sample_uniform(traj, 0.0)


@pytest.mark.parametrize(("duration_s", "rate_hz"),
                         [(1.1, 2.0), (0.0009, 1000.0), (13.0, 0.05), (0.2905, 100.0)])
def test_sample_uniform_ends_at_the_duration_when_the_rate_does_not_divide_it(duration_s,
                                                                            rate_hz):
    s = sample_uniform(PaperTrajectory(duration_s=duration_s), rate_hz)
    whole = int(duration_s * rate_hz)              # the lattice times k / rate within it
    assert len(s) == whole + 2 and s.t_s[-1] == duration_s
    assert np.array_equal(s.t_s[:-1], np.arange(whole + 1) / rate_hz)


@settings(max_examples=200, deadline=None)
@given(duration_s=st.floats(1e-4, 1e3), rate_hz=st.floats(1e-2, 1e4))
def test_uniform_grid_always_ends_at_the_duration(duration_s, rate_hz):
    assume(duration_s * rate_hz < 1e6)
    grid = uniform_grid(duration_s, rate_hz)
    t = grid.times()
    assert t.size == grid.count and t[0] == 0.0
    # The end is a sample (to within the slack that keeps 0.29 s * 100 Hz on the lattice).
    assert abs(t[-1] - duration_s) <= 1e-9 * max(1.0, duration_s * rate_hz) / rate_hz
    # No step longer than the period (the lattice's own steps carry rounding of t's size).
    assert np.all(np.diff(t) > 0.0) and np.all(np.diff(t) <= 1.0 / rate_hz + 4 * EPS * t[-1])
    # Chunks end to end are the whole: 7 samples each, more on a long grid (at most ~1000
    # chunks: 1e6 samples in chunks of 7 were 1.4e5 calls, 30 s of the suite's 200 examples).
    size = 7 + grid.count // 1000
    chunks = np.concatenate([grid.times(k, k + size) for k in range(0, grid.count, size)])
    assert np.array_equal(chunks, t)


# ---------------------------------------------------------------- specs


def test_spec_names_the_paper_trajectories():
    assert isinstance(load_trajectory("paper"), PaperTrajectory)
    assert isinstance(load_trajectory(" paper-smooth "), PaperSmoothTrajectory)


def test_spec_loads_a_csv_path(tmp_path):
    path = tmp_path / "run.CSV"
    path.write_text("t,x,y,z,alpha,beta,gamma\n0,0,0,0,0,0,0\n1,1,0,0,0,0,0\n2,2,0,0,0,0,0\n")
    traj = load_trajectory(str(path))
    assert isinstance(traj, CsvTrajectory) and traj.duration_s == 2.0


def test_spec_ptp_converts_units_to_si():
    move = load_trajectory("ptp:x=20mm,z=-0.01m,alpha=0.1rad,beta=2deg,T=2,start=0.5s,hold=1")
    assert isinstance(move, MinimumJerkMove) and move.name == "ptp"
    np.testing.assert_allclose(move.end_pose, [0.02, 0.0, -0.01, 0.1, math.radians(2.0), 0.0])
    assert np.array_equal(move.start_pose, np.zeros(6))
    assert (move.move_s, move.start_s, move.hold_after_s, move.duration_s) == (2.0, 0.5, 1.0, 3.5)


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("ptp:x=20mm,q=1,T=2", r"unknown key 'q', expected one of x, y, z, alpha, beta, gamma, T, "),
        ("ptp:x=20,T=2", r"key 'x': found no unit in '20', expected a length with unit 'm' or 'mm'"),
        ("ptp:beta=2mm,T=2", r"key 'beta': found unit 'mm' in '2mm', expected an angle with unit 'rad'"),
        ("ptp:T=2ms", r"key 'T': found unit 'ms'"),
        ("ptp:x=abcmm,T=2", r"key 'x': found 'abcmm'"),
        ("ptp:x=20mm", r"missing key 'T'"),
        ("ptp:T=0", r"key 'T': found 0.0, expected a time > 0 and <= 1e\+07 s"),
        ("ptp:T=1,start=-1", r"key 'start': found -1.0, expected a time >= 0 and <= 1e\+07 s"),
        ("ptp:T=1,T=2", r"key 'T' given twice"),
        ("ptp:T=1,,x=1mm", r"found item '', expected KEY=VALUE"),
        ("paperr", r"unknown trajectory 'paperr', expected 'paper', 'paper-smooth', a path ending"),
        ("", r"unknown trajectory '', expected .*ptp:"),
    ],
)
def test_spec_errors_say_what_was_found_and_expected(spec, message):
    with pytest.raises(TrajectoryError, match=message):
        load_trajectory(spec)


def test_trajectory_errors_are_project_errors_and_value_errors():
    from shared.errors import SpmError  # the CLI reports SpmError as bad input (exit 2)

    with pytest.raises(TrajectoryError) as info:
        load_trajectory("nothing")
    assert isinstance(info.value, SpmError) and isinstance(info.value, ValueError)


def test_spec_missing_csv_file_names_it(tmp_path):
    path = tmp_path / "absent.csv"
    with pytest.raises(TrajectoryError, match=re.escape(f"{path}: cannot read the file")):
        load_trajectory(str(path))
