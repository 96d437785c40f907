"""Every instant of the motion is seen by the feasibility check: the end at any rate, every
setpoint at a rate asked too coarse, a fast motion on a slow servo, a minimum-jerk move's
analytic peaks and a CSV's rows between samples; and what cannot be checked is refused."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from pc_host.cli import main
from pc_host.feasibility import (
    MIN_SAMPLES_PER_PERIOD,
    check_samples,
    check_trajectory,
    plan_sampling,
)
from pc_host.trajectory import (
    CsvTrajectory,
    MinimumJerkMove,
    PaperTrajectory,
    TrajectoryError,
    TrajectorySample,
    load_trajectory,
)
from pc_host.trajectory._ptp import PEAK_TAUS
from shared.config import load_config

# A slow servo (100 ms) needs a watchdog of at least two periods to load.
# 0.1 s periods, with gains the discrete loop holds at that period (shared.config's gain rule)
SLOW_SERVO = ["dsp.period_ns=100000000", "hal.watchdog.timeout_s=0.2",
              "control.lambda_rad_s=1", "control.k_n_per_kg=0.05"]


def by_quantity(report) -> dict:
    return {f.quantity: f for f in report.findings}


class Heave:
    """A test trajectory without feature times: z = speed * t, steadily up (m, s)."""

    name = "heave"
    highest_frequency_hz = 0.0

    def __init__(self, duration_s: float, speed_mps: float = 0.1):
        self.duration_s = duration_s
        self.speed_mps = speed_mps

    def feature_times(self) -> np.ndarray:
        return np.zeros(0)

    def sample(self, t_s) -> TrajectorySample:
        t = np.atleast_1d(np.asarray(t_s, dtype=float))
        pose, rate = np.zeros((t.size, 6)), np.zeros((t.size, 6))
        pose[:, 2], rate[:, 2] = self.speed_mps * t, self.speed_mps
        return TrajectorySample(t, pose, rate, np.zeros((t.size, 6)))


# ---------------------------------------------------------------- the end


@pytest.mark.parametrize("rate_hz", [None, 1000.0, 3000.0, 7000.3])
def test_the_end_is_checked_at_every_rate(config, kin, rate_hz):
    """The longest leg of a steady heave is at its end, 1.0005 s, off every grid's lattice:
    a limit between the legs at 1 s and at the end is violated, at the end."""
    traj = Heave(1.0005)
    at_lattice, at_end = kin.leg_lengths(traj.sample([1.0, 1.0005]).pose).max(axis=1)
    limit = (at_lattice + at_end) / 2.0
    c = load_config(overrides=[f"geometry.leg_length_max_m={limit}"])
    longest = by_quantity(check_trajectory(c, traj, rate_hz))["longest leg"]
    assert longest.violated and longest.t_s == 1.0005
    assert longest.value == pytest.approx(at_end, abs=1e-12)


@settings(max_examples=100, deadline=None)
@given(duration_s=st.floats(1e-3, 100.0), rate_hz=st.floats(1e-3, 1e5))
def test_every_plan_ends_at_the_duration(config, duration_s, rate_hz):
    assume(duration_s * max(rate_hz, 1000.0) < 2e5)
    plan = plan_sampling(config, Heave(duration_s), rate_hz)
    t = plan.grid.times()
    assert abs(t[-1] - duration_s) <= 1e-9 * duration_s and t[0] == 0.0
    assert plan.grid.rate_hz == max(rate_hz, 1000.0)


# ---------------------------------------------------------------- coarse rates


def test_a_coarse_rate_on_the_paper_is_raised_to_the_servo_rate(config):
    report = check_trajectory(config, PaperTrajectory(), 0.05)
    assert (report.rate_hz, report.samples) == (1000.0, 13001)
    assert report.notes[0] == ("sampled at 1000 Hz, not at the 0.05 Hz asked: the servo rate "
                               "1/dsp.period_ns (every setpoint the DSP receives)")


def test_spm_check_at_a_coarse_rate_finds_what_the_servo_rate_finds(capsys):
    """At 0.05 Hz the paper used to be judged on its one sample at t = 0 (feasible)."""
    argv = ["check", "paper", "--set", "geometry.leg_length_max_m=0.64"]
    assert main(argv) == 1
    at_servo_rate = capsys.readouterr().err
    assert main([*argv, "--rate-hz", "0.05"]) == 1
    captured = capsys.readouterr()
    assert captured.err == at_servo_rate
    assert "violation: longest leg of leg 5 is 0.645839 m at t = 7.6270 s" in captured.err
    assert "not at the 0.05 Hz asked" in captured.out


def test_a_slow_servo_is_raised_to_resolve_the_fastest_motion():
    """On a 100 ms servo (10 Hz) the paper's 21.1 Hz chirp needs 20 samples a period."""
    c = load_config(overrides=SLOW_SERVO)
    traj = PaperTrajectory()
    report = check_trajectory(c, traj)
    assert report.rate_hz == MIN_SAMPLES_PER_PERIOD * traj.highest_frequency_hz
    assert report.rate_hz == pytest.approx(422.56, abs=1e-9)
    assert report.notes[0] == ("sampled at 422.56 Hz: 20 samples per period of its fastest "
                               "motion (21.13 Hz)")
    # The grid sees the acceleration peak near 12 s within cos(pi / 20) of 1 kHz's finding.
    fine = by_quantity(check_trajectory(load_config(), traj))["peak leg acceleration"]
    coarse = by_quantity(report)["peak leg acceleration"]
    assert math.cos(math.pi / 20) * fine.value <= coarse.value <= fine.value


def test_a_rate_asked_above_the_rule_is_kept(config):
    report = check_trajectory(config, PaperTrajectory(), 2000.0)
    assert (report.rate_hz, report.samples, report.notes[0][:14]) == (2000.0, 26001,
                                                                       "position step ")


def test_a_check_that_needs_too_many_samples_is_refused(capsys):
    assert main(["check", "ptp:z=1mm,T=2e5"]) == 2
    assert "expected at most 1e+08 samples" in capsys.readouterr().err
    for bad in ("0", "-5", "nan", "inf"):
        # argparse refuses it (shared.options); main returns its exit code
        assert main(["check", "paper", "--rate-hz", bad]) == 2
        assert f"--rate-hz: found '{bad}'" in capsys.readouterr().err


# ---------------------------------------------------------------- ptp moves


def test_half_a_metre_in_0_9_ms_is_not_feasible(capsys, config, kin):
    """The move ends between two servo samples; its analytic peaks are checked exactly."""
    traj = load_trajectory("ptp:z=500mm,T=0.0009")
    report = check_trajectory(config, traj)
    found = by_quantity(report)
    speed = found["peak leg speed"]
    mid = traj.sample(0.00045)
    _, ld, _ = kin.leg_motion(mid.pose[0], mid.pose_rate[0], mid.pose_acc[0])
    assert speed.t_s == 0.00045 and speed.value == pytest.approx(np.abs(ld).max(), rel=1e-12)
    assert {f.quantity for f in report.violations} == {
        "longest leg", "peak leg speed", "peak leg acceleration", "peak leg force"}
    assert main(["check", "ptp:z=500mm,T=0.0009"]) == 1
    assert "violation: peak leg speed of leg 1 is 989.479 m/s at t = 0.0004500 s" in \
        capsys.readouterr().err


def test_a_move_s_acceleration_peak_between_its_points_is_a_violation(config, kin):
    """The pose's acceleration peaks at tau = 1/2 -+ sqrt(3)/6, between the move's points
    k/64 and the grid's samples (about 0.1 % below the peak there): a limit just below the
    peak is violated at the peak, and the same samples without the peaks would pass it.
    (1 mm, so that the legs' peaks lie within 1e-4 of tau of the pose's.)"""
    traj = MinimumJerkMove(np.zeros(6), np.array([0, 0, 0.001, 0, 0, 0]), 0.0105)
    peaks_t = traj.move_s * np.array(PEAK_TAUS)
    at_peaks = traj.sample(peaks_t)
    _, _, ldd = kin.leg_motion(at_peaks.pose, at_peaks.pose_rate, at_peaks.pose_acc)
    worst = np.abs(ldd).max(axis=1)
    others = np.setdiff1d(np.union1d(plan_sampling(config, traj).grid.times(),
                                     traj.feature_times()), peaks_t)
    below = by_quantity(check_samples(config, traj.sample(others)))["peak leg acceleration"]
    assert worst.max() * (1 - 2e-3) < below.value < worst.max() * (1 - 5e-4)
    limit = (below.value + worst.max()) / 2.0
    c = load_config(overrides=[f"actuator.acceleration_max_mps2={limit}"])
    acc = by_quantity(check_trajectory(c, traj))["peak leg acceleration"]
    assert acc.violated and acc.t_s == peaks_t[np.argmax(worst)]
    assert acc.value == pytest.approx(worst.max(), rel=1e-12)
    assert not by_quantity(check_samples(c, traj.sample(others)))["peak leg acceleration"] \
        .violated


@pytest.mark.parametrize("spec", ["ptp:x=-40mm,y=25mm,z=-30mm,alpha=6deg,gamma=-10deg,T=0.004",
                                  "ptp:x=30mm,beta=5deg,gamma=8deg,T=0.0007,start=0.0101"])
def test_a_short_move_s_leg_peaks_are_within_0_05_percent(config, kin, spec):
    """What is not exact: the legs' peaks (l_dot = J(X) X_dot) lie near, not at, the pose's
    peaks. Against 200001 samples of the move, the check's values are within 0.05 %."""
    traj = load_trajectory(spec)
    found = by_quantity(check_trajectory(config, traj))
    fine = traj.sample(np.linspace(traj.start_s, traj.start_s + traj.move_s, 200_001))
    _, ld, ldd = kin.leg_motion(fine.pose, fine.pose_rate, fine.pose_acc)
    for quantity, values in (("peak leg speed", ld), ("peak leg acceleration", ldd)):
        best = np.abs(values).max()
        assert best * (1 - 5e-4) <= found[quantity].value <= best * (1 + 1e-12)


# ---------------------------------------------------------------- CSV rows


def _spiky_csv(tmp_path):
    """Rows every 0.1 ms, all at rest but one: t = 1.5 ms commands dz = 2 m/s."""
    t = np.arange(31) * 1e-4
    rate = np.zeros((31, 6))
    rate[15, 2] = 2.0
    rows = np.column_stack([t, np.zeros((31, 6)), rate, np.zeros((31, 6))])
    axes = ["x", "y", "z", "alpha", "beta", "gamma"]
    header = ",".join(["t", *axes, *("d" + a for a in axes), *("dd" + a for a in axes)])
    path = tmp_path / "spike.csv"
    np.savetxt(path, rows, delimiter=",", header=header, comments="", fmt="%.17g")
    return path


@pytest.mark.parametrize("rate_hz", [None, 0.05, 1500.0])
def test_every_csv_row_is_checked_whatever_the_rate(tmp_path, config, rate_hz):
    traj = CsvTrajectory.from_file(_spiky_csv(tmp_path))
    speed = by_quantity(check_trajectory(config, traj, rate_hz))["peak leg speed"]
    assert speed.violated and speed.t_s == traj.rows.t_s[15]
    # The grid alone (1 kHz: 0, 1, 2, 3 ms) interpolates between rows at rest.
    grid = plan_sampling(config, traj, rate_hz).grid.times()
    assert not by_quantity(check_samples(config, traj.sample(grid)))["peak leg speed"].violated


def test_spm_check_of_a_csv_at_a_coarse_rate_finds_the_row(tmp_path, capsys):
    assert main(["check", str(_spiky_csv(tmp_path)), "--rate-hz", "0.05"]) == 1
    captured = capsys.readouterr()
    assert "violation: peak leg speed of leg" in captured.err
    assert "at t = 0.0015 s, limit 1.25 m/s" in captured.err
    rows = np.arange(31) * 1e-4
    besides = sum(1 for t in rows if np.rint(t * 1000.0) / 1000.0 != t)   # not on the grid
    assert f"{besides} feature instants" in captured.out and 27 <= besides < 31
    assert "not at the 0.05 Hz asked" in captured.out


def test_feature_times_outside_the_motion_or_on_the_grid_are_left_out(config):
    class Wild(Heave):
        times = np.array([-1.0, 0.50005, 0.50005, 0.5, 1.0, 1.0003, 2.0])

        def feature_times(self):
            return self.times

    # Outside [0, duration], on the grid's lattice (0.5 s, 1 s) or at its appended end
    # (1.0003 s) they are not checked again.
    assert plan_sampling(config, Wild(1.0)).feature_times.tolist() == [0.50005]
    assert plan_sampling(config, Wild(1.0003)).feature_times.tolist() == [0.50005]
    assert plan_sampling(config, Wild(1.01)).feature_times.tolist() == [0.50005, 1.0003]


def test_a_bad_highest_frequency_is_refused(config):
    traj = Heave(1.0)
    traj.highest_frequency_hz = math.nan
    with pytest.raises(TrajectoryError, match="heave: highest_frequency_hz: found nan"):
        plan_sampling(config, traj)


def test_a_trajectory_that_does_not_say_its_features_is_refused(config):
    class Old:
        name, duration_s = "old", 1.0

        def sample(self, t_s):
            return Heave(1.0).sample(t_s)

    with pytest.raises(TrajectoryError, match="old: found no highest_frequency_hz or "
                                              "feature_times"):
        check_trajectory(config, Old())
