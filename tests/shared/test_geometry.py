"""shared.geometry against independent references, finite differences and its own inverses."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from shared import geometry as geo
from shared.config import Geometry
from tests.shared.workspace import DEG, LIMITS, poses, rates

# Any orientation short of gimbal lock (|beta| < 89 deg).
# Tolerances are 2-10x the largest error seen over 300 random samples: ~2e-16 for closed
# forms, ~2e-15 for the Euler-angle round trip, ~1e-10 for central differences (h = 1e-6).
angles = st.tuples(st.floats(-np.pi, np.pi), st.floats(-89 * DEG, 89 * DEG),
                   st.floats(-np.pi, np.pi)).map(np.array)


def scipy_rotation(alpha, beta, gamma) -> np.ndarray:
    return Rotation.from_euler("ZYX", [gamma, beta, alpha]).as_matrix()


def test_the_module_imports_nothing_but_numpy():
    tree = ast.parse(Path(geo.__file__).read_text())
    names = {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    names |= {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    assert names == {"__future__", "typing", "numpy"}


@settings(max_examples=100, deadline=None)
@given(angles)
def test_rotation_is_rz_ry_rx_and_euler_angles_invert_it(a):
    rot = geo.rotation_matrix(*a)
    assert np.allclose(rot, scipy_rotation(*a), atol=1e-15)
    # Both ways round (alpha, gamma in (-pi, pi], |beta| < pi/2): angles -> R -> angles and
    # R -> angles -> R; near +-pi the angle may come back as its 2 pi twin.
    back = geo.euler_angles(rot)
    assert np.allclose(np.angle(np.exp(1j * (back - a))), 0.0, atol=1e-14)
    assert np.allclose(geo.rotation_matrix(*back), rot, atol=1e-14)


def test_rotation_and_euler_maps_broadcast_over_leading_dims():
    a = np.random.default_rng(2).uniform(-1, 1, (4, 5, 3))
    rot, e = geo.rotation_matrix(*a.T), geo.euler_rate_matrix(a.T[1], a.T[2])
    assert rot.shape == e.shape == (5, 4, 3, 3)
    assert np.array_equal(rot[3, 2], geo.rotation_matrix(*a[2, 3]))
    assert np.array_equal(e[3, 2], geo.euler_rate_matrix(a[2, 3, 1], a[2, 3, 2]))
    assert np.array_equal(geo.euler_angles(rot)[3, 2], geo.euler_angles(rot[3, 2]))


def test_one_matrix_gives_the_doubles_of_a_stack_of_them_nan_and_rounding_included():
    # One matrix takes a cheaper path (the sim board's truth, every tick): the same answers.
    a = np.random.default_rng(3).uniform(-1.5, 1.5, (2000, 3))
    rot = geo.rotation_matrix(*a.T)
    rot[0, 2, 0] = 1.0 + 1e-15                   # rounding past +-1: clipped, not NaN
    rot[1, 2, 0] = -1.0 - 1e-15
    rot[2] = np.nan
    one = np.array([geo.euler_angles(r) for r in rot])
    assert np.array_equal(one, geo.euler_angles(rot), equal_nan=True)
    assert np.isnan(one[2]).all() and np.isfinite(one[:2]).all()


@settings(max_examples=50, deadline=None)
@given(poses, rates)
def test_platform_twist_omega_is_r_dot_r_transpose(pose, rate):
    h = 1e-6
    r_dot = (geo.rotation_matrix(*(pose[3:] + h * rate[3:]))
             - geo.rotation_matrix(*(pose[3:] - h * rate[3:]))) / (2 * h)
    w_hat = r_dot @ geo.rotation_matrix(*pose[3:]).T
    twist = geo.platform_twist(pose, rate)
    assert np.array_equal(twist[:3], rate[:3])
    assert np.allclose(twist[3:], [w_hat[2, 1], w_hat[0, 2], w_hat[1, 0]], atol=3e-10)


@settings(max_examples=100, deadline=None)
@given(poses)
def test_legs_match_an_independent_ik(config, pose):
    g = config.geometry
    t = np.array([pose[0], pose[1], g.neutral_height_m + pose[2]])
    vectors = t + g.platform_joints_m @ scipy_rotation(*pose[3:]).T - g.base_joints_m
    leg = geo.legs(g, pose)
    assert np.allclose(leg.vectors_m, vectors, atol=1e-15)
    assert np.allclose(leg.lengths_m, np.linalg.norm(vectors, axis=1), atol=1e-15)
    assert np.allclose(leg.directions * leg.lengths_m[:, None], vectors, atol=1e-15)
    assert np.array_equal(leg.position_m, t)
    assert np.allclose(leg.vectors_m - leg.offsets_m, t - g.base_joints_m, atol=1e-15)
    assert np.array_equal(geo.leg_lengths(g, pose), leg.lengths_m)


def test_legs_of_a_stack_of_poses_are_those_of_each(config):
    p = np.random.default_rng(3).uniform(-1, 1, (3, 7, 6)) * LIMITS
    stacked = geo.legs(config.geometry, p)
    one = geo.legs(config.geometry, p[2, 4])
    for got, want in zip(stacked, one, strict=True):
        assert got.shape == (3, 7) + want.shape
        assert np.allclose(got[2, 4], want, atol=1e-16)
    assert geo.jacobian(config.geometry, p).shape == (3, 7, 6, 6)


def test_pose_shape_is_checked(config):
    for bad in (np.zeros(5), np.zeros((4, 3)), 0.0):
        with pytest.raises(ValueError, match=r"pose array: found shape .*, expected \(6,\)"):
            geo.legs(config.geometry, bad)


@settings(max_examples=100, deadline=None)
@given(poses)
def test_jacobian_is_the_derivative_of_the_leg_lengths(config, pose):
    g, h = config.geometry, 1e-6
    fd = np.column_stack([(geo.leg_lengths(g, pose + h * e) - geo.leg_lengths(g, pose - h * e))
                          / (2 * h) for e in np.eye(6)])
    assert np.allclose(geo.jacobian(g, pose), fd, atol=1e-9)


@settings(max_examples=100, deadline=None)
@given(poses, rates)
def test_leg_velocities_are_time_derivatives(config, pose, rate):
    g, h = config.geometry, 1e-6
    leg = geo.legs(g, pose)
    twist = geo.platform_twist(pose, rate)
    move = geo.leg_velocities(leg, twist)
    plus, minus = geo.legs(g, pose + h * rate), geo.legs(g, pose - h * rate)
    assert np.allclose(move.joint_velocities_mps,
                       (plus.vectors_m - minus.vectors_m) / (2 * h), atol=1e-9)
    assert np.allclose(move.direction_rates,
                       (plus.directions - minus.directions) / (2 * h), atol=1e-9)
    # The two Jacobians on their own rates: l_dot = J_t [v; omega] = J X_dot.
    jt = geo.twist_jacobian(leg.offsets_m, leg.directions)
    assert np.allclose(jt @ twist, move.rates_mps, atol=1e-15)
    assert np.allclose(geo.jacobian(g, pose) @ rate, move.rates_mps, atol=1e-15)


def test_condition_number_is_the_1_norm_one():
    rng = np.random.default_rng(4)
    jac = rng.normal(size=(20, 6, 6))
    want = [np.abs(j).sum(axis=0).max() * np.abs(np.linalg.inv(j)).sum(axis=0).max()
            for j in jac]
    assert np.allclose(geo.condition_number(jac), want, rtol=1e-12)
    # Not the 2-norm one: for these matrices the two differ by more than the tolerance.
    assert not np.allclose(geo.condition_number(jac), np.linalg.cond(jac), rtol=1e-3)
    singular = jac[0].copy()
    singular[5] = singular[4]
    assert geo.condition_number(singular) == np.inf


def test_condition_number_of_the_default_neutral_pose(config):
    # The figure _config.py's margin is stated against (26.6).
    cond = geo.condition_number(geo.jacobian(config.geometry, np.zeros(6)))
    assert cond == pytest.approx(26.6, abs=0.05)


def test_outside_stroke_ends_and_nan():
    lengths = np.array([[0.50, 0.51, 0.60, 0.71, 0.72, np.nan]])
    assert geo.outside_stroke(lengths, 0.51, 0.71).tolist() == [
        [True, False, False, False, True, True]]
    assert geo.outside_stroke(lengths, 0.51, 0.71, strict=True).tolist() == [
        [True, True, False, True, True, True]]


def test_universal_joint_frames(config):
    g = config.geometry
    frames = geo.universal_joint_frames(g)
    assert frames.shape == (6, 3, 3) and not frames.flags.writeable
    for f in frames:
        assert np.allclose(f @ f.T, np.eye(3), atol=1e-15)
        assert np.allclose(np.cross(f[0], f[1]), f[2], atol=1e-15)   # right-handed
    assert np.allclose(frames[:, 0, 2], 0.0, atol=1e-15)              # e1 horizontal
    assert np.array_equal(frames[:, 2], geo.neutral_directions(g))
    n0 = (g.platform_joints_m + [0, 0, g.neutral_height_m]) - g.base_joints_m
    assert np.allclose(frames[:, 2], n0 / np.linalg.norm(n0, axis=1)[:, None], atol=1e-15)


@settings(max_examples=50, deadline=None)
@given(poses, rates)
def test_universal_joint_angles_rebuild_the_leg_direction(config, pose, rate):
    g, h = config.geometry, 1e-6
    frames = geo.universal_joint_frames(g)

    def angles(p, v):
        leg = geo.legs(g, p)
        move = geo.leg_velocities(leg, geo.platform_twist(p, v))
        return leg, geo.universal_joint_angles(frames, leg.directions, move.direction_rates)

    leg, (t1, t2, t1d, t2d) = angles(pose, rate)
    e1, e2, e3 = frames[:, 0], frames[:, 1], frames[:, 2]
    n = (np.sin(t2)[:, None] * e1 - (np.cos(t2) * np.sin(t1))[:, None] * e2
         + (np.cos(t2) * np.cos(t1))[:, None] * e3)
    assert np.allclose(n, leg.directions, atol=1e-15)
    _, (p1, p2, _, _) = angles(pose + h * rate, rate)
    _, (m1, m2, _, _) = angles(pose - h * rate, rate)
    assert np.allclose(t1d, (p1 - m1) / (2 * h), atol=1e-9)
    assert np.allclose(t2d, (p2 - m2) / (2 * h), atol=1e-9)


def test_any_layout_object_will_do(config):
    class Bare:   # the Layout protocol: three attributes, nothing of shared.config
        base_joints_m = config.geometry.base_joints_m
        platform_joints_m = config.geometry.platform_joints_m
        neutral_height_m = config.geometry.neutral_height_m

    pose = np.array([0.01, -0.02, 0.015, 3 * DEG, -2 * DEG, 5 * DEG])
    assert isinstance(config.geometry, Geometry)
    assert np.array_equal(geo.leg_lengths(Bare(), pose), config.geometry.leg_lengths_m(pose))
