"""The feasibility check as the PC host calls it (``pc_host.feasibility``) and as ``spm check``
renders it: each limit violated on its own, by exactly the quantity it watches."""

from __future__ import annotations

import numpy as np
import pytest

from pc_host.cli import main
from pc_host.feasibility import (
    MAX_STEP_NOTES,
    FeasibilityReport,
    check_samples,
    check_trajectory,
)
from pc_host.trajectory import (
    PaperSmoothTrajectory,
    PaperTrajectory,
    TrajectorySample,
    sample_uniform,
)
from shared.config import load_config

# A decelerating heave: z rate falls from 0.3 m/s to 0 at a constant 30 m/s^2 over 10 ms.
# The legs' acceleration is about -27 m/s^2 throughout (dl/dz ~ 0.9 at neutral) and never
# positive: only the magnitude of a deceleration can exceed the 20 m/s^2 limit.
_DECEL_MPS2, _V0_MPS = 30.0, 0.3


def decelerating_heave() -> TrajectorySample:
    t = np.arange(11) * 1e-3
    pose, rate, acc = np.zeros((11, 6)), np.zeros((11, 6)), np.zeros((11, 6))
    pose[:, 2] = _V0_MPS * t - 0.5 * _DECEL_MPS2 * t**2
    rate[:, 2] = _V0_MPS - _DECEL_MPS2 * t
    acc[:, 2] = -_DECEL_MPS2
    return TrajectorySample(t, pose, rate, acc)


def by_quantity(report: FeasibilityReport) -> dict:
    return {f.quantity: f for f in report.findings}


def test_paper_report_is_feasible_with_its_two_steps_noted(config):
    report = check_trajectory(config, PaperTrajectory())
    assert report.feasible and report.violations == ()
    assert (report.rate_hz, report.samples, report.feature_samples) == (1000.0, 13001, 0)
    assert [f.quantity for f in report.findings] == [
        "shortest leg", "longest leg", "peak leg speed", "peak leg acceleration",
        "worst Jacobian condition (1-norm)", "peak leg force", "RMS leg force"]
    assert len(report.notes) == 2 and "t = 0.1990 and 0.2000 s" in report.notes[0]


def test_shortest_leg_is_the_minimum_over_time_and_legs(config, kin):
    sample = sample_uniform(PaperSmoothTrajectory(), 200.0)
    lengths = np.array([kin.leg_lengths(x) for x in sample.pose])
    k, leg = np.unravel_index(np.argmin(lengths), lengths.shape)
    assert lengths.min() < 0.58 < lengths.max() < config.geometry.leg_length_max_m
    for lo, violated in ((config.geometry.leg_length_min_m, False), (0.58, True)):
        c = load_config(overrides=[f"geometry.leg_length_min_m={lo}"])
        shortest = by_quantity(check_samples(c, sample))["shortest leg"]
        assert shortest.value == pytest.approx(lengths[k, leg], abs=1e-12)
        assert (shortest.t_s, shortest.leg, shortest.limit) == (sample.t_s[k], leg + 1, lo)
        assert shortest.violated is violated


def test_shortest_leg_violation_alone_fails_spm_check(capsys):
    assert main(["check", "paper-smooth", "--rate-hz", "200",
                 "--set", "geometry.leg_length_min_m=0.58"]) == 1
    out = capsys.readouterr().err
    assert out.count("violation:") == 1
    assert "violation: shortest leg of leg" in out and "limit 0.58 m" in out


def test_a_deceleration_beyond_the_limit_is_a_violation(config, kin):
    sample = decelerating_heave()
    _, _, ldd = kin.leg_motion(sample.pose, sample.pose_rate, sample.pose_acc)
    assert ldd.max() < 0.0 and -ldd.min() > config.actuator.acceleration_max_mps2 + 5.0
    # 10 ms of braking needs about 400 N RMS on leg 5, above the 240 N rated force: this
    # test watches the acceleration alone, so the rating is raised out of the way.
    report = check_samples(load_config(overrides=["actuator.force_rated_n=450"]), sample)
    acc = by_quantity(report)["peak leg acceleration"]
    assert acc.violated and acc.value == pytest.approx(-ldd.min(), rel=1e-12)
    assert [f.quantity for f in report.violations] == ["peak leg acceleration"]


def test_a_deceleration_beyond_the_limit_fails_spm_check(tmp_path, capsys):
    s = decelerating_heave()
    path = tmp_path / "brake.csv"
    header = "t,x,y,z,alpha,beta,gamma,dx,dy,dz,dalpha,dbeta,dgamma," \
             "ddx,ddy,ddz,ddalpha,ddbeta,ddgamma"
    rows = np.column_stack([s.t_s, s.pose, s.pose_rate, s.pose_acc])
    np.savetxt(path, rows, delimiter=",", header=header, comments="", fmt="%.17g")
    assert main(["check", str(path), "--set", "actuator.force_rated_n=450"]) == 1
    out = capsys.readouterr().err
    assert out.count("violation:") == 1 and "violation: peak leg acceleration" in out


def test_a_nan_is_a_violation(config):
    t = np.array([0.0, 0.001, 0.002])
    rate = np.zeros((3, 6))
    rate[1, 0] = np.nan
    report = check_samples(config, TrajectorySample(t, np.zeros((3, 6)), rate,
                                                    np.zeros((3, 6))))
    speed = by_quantity(report)["peak leg speed"]
    assert speed.violated and np.isnan(speed.value) and speed.t_s == 0.001
    assert not report.feasible


def test_many_position_steps_are_listed_up_to_ten_and_counted(config):
    """A staircase of 15 steps of 1 mm in z (zero rates): 10 notes and a count of the rest."""
    t = np.arange(16) * 1e-3
    pose = np.zeros((16, 6))
    pose[:, 2] = np.arange(16) * 1e-3
    report = check_samples(config, TrajectorySample(t, pose, np.zeros((16, 6)),
                                                    np.zeros((16, 6))), chunk_samples=4)
    assert len(report.notes) == MAX_STEP_NOTES + 1
    assert report.notes[0].startswith("position step between t = 0.0000 and 0.0010 s")
    assert report.notes[9].startswith("position step between t = 0.0090 and 0.0100 s")
    assert report.notes[-1] == "... and 5 more position step(s)"
