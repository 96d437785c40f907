"""The feasibility check judges the forces: the nominal model's peak force per leg against the
peak force, its RMS over the run against the rated force, and a singular pose."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pc_host.cli import main
from pc_host.feasibility import check_samples, check_trajectory
from pc_host.trajectory import (
    PaperSmoothTrajectory,
    PaperTrajectory,
    TrajectorySample,
    sample_uniform,
)
from shared.config import load_config
from shared.dynamics import DynamicsModel

HEAVY = ["platform.mass_kg=250"]


def by_quantity(report) -> dict:
    return {f.quantity: f for f in report.findings}


def nominal_forces(config, traj):
    s = sample_uniform(traj, 1000.0)
    return s.t_s, DynamicsModel(config.machine).forces(s.pose, s.pose_rate, s.pose_acc)


def test_the_paper_is_within_both_force_ratings_at_the_default(config):
    """Peak 592 N of 720 N, RMS 218 N of 240 N (leg 1): feasible, with 18 % and 9 % to spare."""
    t, f = nominal_forces(config, PaperTrajectory())
    found = by_quantity(check_trajectory(config, PaperTrajectory()))
    peak, rms = found["peak leg force"], found["RMS leg force"]
    assert not peak.violated and not rms.violated
    k, leg = np.unravel_index(np.argmax(np.abs(f)), f.shape)
    assert (peak.value, peak.t_s, peak.leg, peak.limit) == (abs(f[k, leg]), t[k], leg + 1, 720.0)
    assert peak.value == pytest.approx(591.6, abs=0.1)
    expected_rms = np.sqrt(np.mean(f * f, axis=0))
    assert rms.value == pytest.approx(expected_rms.max(), rel=1e-12)
    assert (rms.t_s, rms.leg, rms.limit) == (None, int(np.argmax(expected_rms)) + 1, 240.0)
    assert rms.value == pytest.approx(217.9, abs=0.1)


def test_a_250_kg_platform_violates_the_peak_and_the_rated_force():
    heavy = load_config(overrides=HEAVY)
    t, f = nominal_forces(heavy, PaperTrajectory())
    report = check_trajectory(heavy, PaperTrajectory())
    assert [v.quantity for v in report.violations] == ["peak leg force", "RMS leg force"]
    peak, rms = report.violations
    assert peak.value == np.abs(f).max() and peak.value == pytest.approx(1524.2, abs=0.1)
    assert rms.value == pytest.approx(np.sqrt(np.mean(f * f, axis=0)).max(), rel=1e-12)
    assert rms.value == pytest.approx(566.7, abs=0.1)


def test_spm_check_of_a_250_kg_platform_fails_naming_both_forces(capsys):
    assert main(["check", "paper", "--set", *HEAVY]) == 1
    err = capsys.readouterr().err.splitlines()
    assert err == ["violation: peak leg force of leg 1 is 1524.15 N at t = 11.5630 s, "
                   "limit 720 N",
                   "violation: RMS leg force of leg 1 is 566.723 N over the run, limit 240 N"]


def test_rms_above_the_rated_force_alone_is_a_violation(capsys):
    """paper-smooth needs 213 N RMS and 636 N peak: against a 200 N rating only the RMS."""
    c = load_config(overrides=["actuator.force_rated_n=200"])
    report = check_trajectory(c, PaperSmoothTrajectory())
    assert [v.quantity for v in report.violations] == ["RMS leg force"]
    assert report.violations[0].value == pytest.approx(212.9, abs=0.1)
    assert main(["check", "paper-smooth", "--set", "actuator.force_rated_n=200"]) == 1
    assert "violation: RMS leg force of leg 1 is 212.9 N over the run, limit 200 N" in \
        capsys.readouterr().err


def test_the_peak_force_alone_is_a_violation():
    c = load_config(overrides=["actuator.force_peak_n=600"])
    report = check_trajectory(c, PaperSmoothTrajectory())
    assert [v.quantity for v in report.violations] == ["peak leg force"]
    assert report.violations[0].value == pytest.approx(635.9, abs=0.1)


def test_nan_forces_are_violations(config):
    """A sample whose forces cannot be computed is never passed over."""
    t = np.array([0.0, 0.001, 0.002])
    acc = np.zeros((3, 6))
    acc[1, 2] = np.nan
    found = by_quantity(check_samples(config, TrajectorySample(t, np.zeros((3, 6)),
                                                               np.zeros((3, 6)), acc)))
    peak, rms = found["peak leg force"], found["RMS leg force"]
    assert peak.violated and math.isnan(peak.value) and peak.t_s == 0.001
    assert rms.violated and math.isnan(rms.value)


def test_a_singular_pose_is_a_violation(config):
    """At gamma = 90 deg the Jacobian of the default machine is singular: the conditioning is
    infinite and the forces unbounded (1e19 N, or NaN where the solve fails)."""
    t = np.array([0.0, 0.001, 0.002])
    pose = np.zeros((3, 6))
    pose[1, 5] = math.pi / 2
    report = check_samples(config, TrajectorySample(t, pose, np.zeros((3, 6)), np.zeros((3, 6))))
    found = by_quantity(report)
    # inf, or beyond 1/eps where LAPACK's estimate stays finite (it differs between builds)
    assert found["worst Jacobian condition (1-norm)"].value > 1e15
    assert found["worst Jacobian condition (1-norm)"].violated
    assert found["peak leg force"].violated and found["peak leg force"].t_s == 0.001
    assert not found["peak leg force"].value <= 1e12


def test_spm_dynamics_warns_of_samples_outside_the_stroke_and_exits_0(tmp_path, capsys, kin):
    s = sample_uniform(PaperSmoothTrajectory(), 1000.0)    # 100 Hz asked: the servo's rate
    l = kin.leg_lengths(s.pose)
    over = l > 0.64
    k, leg = np.argwhere(over)[0]
    out = tmp_path / "forces.csv"
    assert main(["dynamics", "paper-smooth", "--rate-hz", "100", "-o", str(out),
                 "--set", "geometry.leg_length_max_m=0.64"]) == 0
    err = capsys.readouterr().err
    assert (f"spm dynamics: warning: {over.any(axis=1).sum()} sample(s) outside the stroke, "
            f"first at t = {s.t_s[k]:.4f} s, leg {leg + 1}: {l[k, leg]:.6f} m, stroke "
            "0.51..0.64 m (see spm check)\n") in err
    assert err.count("outside the stroke") == 1
    assert out.read_text().count("\n") == 13 * 1000 + 2         # the file is written whole
    assert main(["dynamics", "paper-smooth", "--rate-hz", "100", "-o", str(out)]) == 0
    assert "outside the stroke" not in capsys.readouterr().err
