"""Newton-Raphson forward kinematics: round trips, warm starts, convergence order, statuses."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from pc_host.trajectory import PaperTrajectory, sample_uniform
from shared.kinematics import FkStatus, ForwardKinematics

DEG = np.pi / 180.0


def solver(config, **settings_overrides):
    s = dataclasses.replace(config.kinematics, **settings_overrides)
    return ForwardKinematics(config.geometry, s)


def in_stroke(config, lengths):
    g = config.geometry
    return bool(np.all((lengths >= g.leg_length_min_m) & (lengths <= g.leg_length_max_m)))


# Poses within +-10 deg and a translation box; those whose legs leave the stroke are assumed
# away (hypothesis draws others instead, and says so if too few are left).
workspace = st.tuples(
    st.floats(-0.08, 0.08), st.floats(-0.08, 0.08), st.floats(-0.06, 0.06),
    st.floats(-10 * DEG, 10 * DEG), st.floats(-10 * DEG, 10 * DEG),
    st.floats(-10 * DEG, 10 * DEG)).map(np.array)


@settings(max_examples=300, deadline=None)
@given(workspace)
def test_cold_start_from_neutral_recovers_every_pose_in_the_stroke(config, kin, pose):
    lengths = kin.leg_lengths(pose)
    assume(in_stroke(config, lengths))
    result = solver(config).solve(lengths)
    assert result.status is FkStatus.CONVERGED, result
    assert result.residual_m < config.kinematics.fk_tolerance_m
    assert np.allclose(result.pose, pose, atol=1e-8)


def test_cold_start_covers_the_corners_of_the_workspace(config, kin):
    # Every corner of +-10 deg with translations that keep the legs inside the stroke.
    corners = np.array(np.meshgrid(*[[-1, 1]] * 6)).reshape(6, -1).T
    solved = 0
    for scale in (0.02, 0.01, 0.0):
        for c in corners:
            pose = c * np.array([scale, scale, scale, 10 * DEG, 10 * DEG, 10 * DEG])
            lengths = kin.leg_lengths(pose)
            if in_stroke(config, lengths):
                result = solver(config).solve(lengths)
                assert result.ok and np.allclose(result.pose, pose, atol=1e-8), (pose, result)
                solved += 1
    assert solved >= 64


@settings(max_examples=100, deadline=None)
@given(workspace, st.lists(st.floats(-1, 1), min_size=6, max_size=6))
def test_warm_start_from_a_nearby_pose(config, kin, pose, nudge):
    lengths = kin.leg_lengths(pose)
    assume(in_stroke(config, lengths))
    fk = solver(config)
    fk.reset(pose + np.array(nudge) * np.array([1e-4, 1e-4, 1e-4, 1e-3, 1e-3, 1e-3]))
    result = fk.solve(lengths)
    assert result.ok and result.iterations <= 3
    assert np.allclose(fk.last_pose, pose, atol=1e-9)


def test_warm_start_along_the_paper_trajectory_at_1khz(config, kin):
    sample = sample_uniform(PaperTrajectory(), 1000.0)
    lengths = kin.leg_lengths(sample.pose)
    fk = solver(config)
    iterations = np.empty(len(sample), dtype=int)
    for i, l in enumerate(lengths):
        result = fk.solve(l)
        assert result.ok, (sample.t_s[i], result)
        iterations[i] = result.iterations
        assert np.allclose(result.pose, sample.pose[i], atol=1e-8)
    assert np.percentile(iterations, 99) <= 2
    # Only the two position steps of eq. (10) need more than two steps.
    assert np.count_nonzero(iterations > 2) <= 2


def test_convergence_is_quadratic(config, kin):
    pose = np.array([0.02, -0.015, 0.01, 4 * DEG, -3 * DEG, 6 * DEG])
    lengths = kin.leg_lengths(pose)
    # Residuals after 1, 2, 3 steps from neutral (the iteration limit stops the solve).
    errors = []
    for n in (1, 2, 3):
        result = solver(config, fk_max_iterations=n, fk_tolerance_m=1e-15).solve(lengths)
        errors.append(np.max(np.abs(kin.leg_lengths(result.pose) - lengths)))
    e1, e2, e3 = errors
    assert e3 < 1e-10 < e2 < e1
    # e_{k+1} <= C e_k^2 with one constant C for both steps (linear would give e3 ~ e2^2/e1).
    c = e2 / e1**2
    assert e3 <= 10 * c * e2**2


def test_iteration_limit(config, kin):
    lengths = kin.leg_lengths(np.array([0.03, 0.03, 0.03, 0.1, 0.1, 0.1]))
    result = solver(config, fk_max_iterations=1).solve(lengths)
    assert result.status is FkStatus.ITERATION_LIMIT and result.iterations == 1
    assert result.residual_m > config.kinematics.fk_tolerance_m


def test_divergence_limit(config, kin):
    fk = solver(config, fk_divergence_limit_m=1e-7)
    lengths = kin.leg_lengths(np.array([0.03, 0.0, 0.0, 0.1, 0.0, 0.0]))
    result = fk.solve(lengths)
    assert result.status is FkStatus.DIVERGED and result.iterations == 1
    assert result.residual_m > 1e-7
    # A wild start (far outside any sensible pose) diverges rather than raising.
    result = solver(config).solve_from(kin.leg_lengths(np.zeros(6)),
                                       np.array([5.0, -5.0, 3.0, 3.0, 3.0, 3.0]))
    assert result.status is FkStatus.DIVERGED


def test_singular_by_condition_limit(config, kin):
    # Near the solution every iterate's J has the 1-norm condition of J at the pose, so a
    # limit 1 % below it is singular and 1 % above converges: this pins the measure.
    pose = np.array([0.01, -0.02, 0.015, 3 * DEG, -2 * DEG, 5 * DEG])
    cond = np.linalg.cond(kin.jacobian(pose), 1)
    lengths = kin.leg_lengths(pose)
    start = pose + 1e-5
    assert solver(config, fk_condition_limit=0.99 * cond).solve_from(
        lengths, start).status is FkStatus.SINGULAR
    assert solver(config, fk_condition_limit=1.01 * cond).solve_from(lengths, start).ok
    assert kin.condition(pose) == pytest.approx(cond)


@pytest.mark.parametrize("lengths", [
    [np.nan, 0.6, 0.6, 0.6, 0.6, 0.6],
    [0.6, 0.6, 0.6, 0.6, 0.6, 0.40],  # below the stroke
    [0.6, 0.6, 0.6, 0.9, 0.6, 0.6],  # above the stroke
    [0.6] * 5,  # wrong shape
    [0.6],  # one length must not stand for six
    0.6,
    [[0.6] * 6],
    "six legs",
])
def test_invalid_input(config, lengths):
    fk = solver(config)
    fk.reset(np.full(6, 0.01))
    result = fk.solve(lengths)
    assert result.status is FkStatus.INVALID_INPUT and result.iterations == 0
    assert np.array_equal(fk.last_pose, np.full(6, 0.01))


def test_failed_solve_keeps_the_warm_start(config, kin):
    pose = np.array([0.01, 0.0, 0.0, 0.0, 0.0, 0.0])
    fk = solver(config)
    assert fk.solve(kin.leg_lengths(pose)).ok
    fk.solve(np.full(6, np.nan))
    assert np.allclose(fk.last_pose, pose, atol=1e-10)


@pytest.mark.parametrize("guess", [np.zeros(3), np.zeros((1, 6)), "neutral", None])
def test_invalid_start_pose(config, kin, guess):
    result = solver(config).solve_from(kin.leg_lengths(np.zeros(6)), guess)
    assert result.status is FkStatus.INVALID_INPUT and result.iterations == 0


def test_reset_rejects_a_bad_warm_start(config):
    fk = solver(config)
    for bad in (np.full(6, np.nan), 0.5, np.zeros(5)):
        with pytest.raises(ValueError, match="warm-start pose"):
            fk.reset(bad)
    assert np.array_equal(fk.last_pose, np.zeros(6))


def test_never_raises_and_reaches_every_outcome(config):
    # Lengths anywhere in the stroke (most are unreachable together), from starts near and
    # far: the Newton loop runs, and each outcome is a status, never an exception.
    rng = np.random.default_rng(7)
    g = config.geometry
    fk = solver(config, fk_max_iterations=6)
    seen = set()
    for _ in range(3000):
        lengths = rng.uniform(g.leg_length_min_m, g.leg_length_max_m, 6)
        guess = rng.normal(scale=rng.choice([0.01, 0.3, 3.0]), size=6)
        result = fk.solve_from(lengths, guess)
        seen.add(result.status)
        if result.ok:
            assert result.residual_m < config.kinematics.fk_tolerance_m
    assert {FkStatus.CONVERGED, FkStatus.ITERATION_LIMIT, FkStatus.DIVERGED} <= seen


@settings(max_examples=200, deadline=None)
@given(st.lists(st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                          st.floats(0.4, 0.8)), min_size=6, max_size=6))
def test_never_raises_on_garbage(config, lengths):
    result = solver(config).solve(np.array(lengths))
    assert isinstance(result.status, FkStatus)
    if result.ok:
        assert result.residual_m < config.kinematics.fk_tolerance_m
