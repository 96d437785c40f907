"""Inverse kinematics and Jacobians against independent references and finite differences."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from scipy.spatial.transform import Rotation

from shared.kinematics import euler_rate_matrix, rotation_matrix
from tests.shared.workspace import LIMITS, poses, rates


def reference_lengths(config, pose):
    """IK written the obvious way, with scipy's rotation: |t + R a_i - b_i|."""
    g = config.geometry
    rot = Rotation.from_euler("ZYX", [pose[5], pose[4], pose[3]]).as_matrix()
    t = np.array([pose[0], pose[1], g.neutral_height_m + pose[2]])
    return np.linalg.norm(t + g.platform_joints_m @ rot.T - g.base_joints_m, axis=1)


@settings(max_examples=200, deadline=None)
@given(poses)
def test_ik_matches_an_independent_reference(config, kin, pose):
    assert np.allclose(kin.leg_lengths(pose), reference_lengths(config, pose), atol=1e-14)


@settings(max_examples=50, deadline=None)
@given(poses)
def test_the_configs_numpy_ik_agrees_with_the_compiled_one(config, kin, pose):
    assert np.allclose(config.geometry.leg_lengths_m(pose), kin.leg_lengths(pose), atol=1e-14)


def test_neutral_legs(config, kin):
    assert np.allclose(kin.leg_lengths(np.zeros(6)), config.geometry.leg_lengths_m())


def test_batch_equals_one_by_one(kin):
    rng = np.random.default_rng(1)
    batch = rng.uniform(-1, 1, (50, 6)) * LIMITS
    assert np.array_equal(kin.leg_lengths(batch), np.array([kin.leg_lengths(x) for x in batch]))
    v, a = rng.normal(size=(2, 50, 6))
    l, ld, ldd = kin.leg_motion(batch, v, a)
    for i in (0, 17, 49):
        one = kin.leg_motion(batch[i], v[i], a[i])
        assert np.array_equal(one[1], ld[i]) and np.array_equal(one[2], ldd[i])


def test_pose_array_shape_is_checked(kin):
    with pytest.raises(ValueError, match=r"found shape \(5,\), expected \(6,\) or \(N, 6\)"):
        kin.leg_lengths(np.zeros(5))
    # The compiled kernels do no bounds checks: a short pose must not be read past its end.
    for call in (kin.jacobian, kin.legs, lambda x: kin.jacobian_dot(x, np.zeros(6))):
        with pytest.raises(ValueError, match=r"found shape \(3,\), expected \(6,\)"):
            call(np.zeros(3))


@settings(max_examples=50, deadline=None)
@given(poses)
def test_rotation_is_rz_ry_rx(pose):
    a, b, g = pose[3:]
    rx = Rotation.from_rotvec([a, 0, 0]).as_matrix()
    ry = Rotation.from_rotvec([0, b, 0]).as_matrix()
    rz = Rotation.from_rotvec([0, 0, g]).as_matrix()
    assert np.allclose(rotation_matrix(a, b, g), rz @ ry @ rx, atol=1e-15)


@settings(max_examples=50, deadline=None)
@given(poses, rates)
def test_euler_rate_matrix_gives_the_angular_velocity(pose, rate):
    # omega^ = R_dot R^T, with R_dot by central differences along the angle rates.
    h = 1e-6
    rp = rotation_matrix(*(pose[3:] + h * rate[3:]))
    rm = rotation_matrix(*(pose[3:] - h * rate[3:]))
    w_hat = (rp - rm) / (2 * h) @ rotation_matrix(*pose[3:]).T
    omega = np.array([w_hat[2, 1], w_hat[0, 2], w_hat[1, 0]])
    assert np.allclose(euler_rate_matrix(pose[4], pose[5]) @ rate[3:], omega, atol=1e-8)


@settings(max_examples=100, deadline=None)
@given(poses)
def test_jacobian_is_the_derivative_of_ik(kin, pose):
    h = 1e-6
    fd = np.column_stack([(kin.leg_lengths(pose + h * e) - kin.leg_lengths(pose - h * e)) / (2 * h)
                          for e in np.eye(6)])
    assert np.allclose(kin.jacobian(pose), fd, atol=1e-8)


@settings(max_examples=100, deadline=None)
@given(poses, rates)
def test_jacobian_dot_is_the_time_derivative_of_j(kin, pose, rate):
    h = 1e-6
    fd = (kin.jacobian(pose + h * rate) - kin.jacobian(pose - h * rate)) / (2 * h)
    assert np.allclose(kin.jacobian_dot(pose, rate), fd, atol=1e-7)


@settings(max_examples=50, deadline=None)
@given(poses, rates)
def test_twist_jacobian_and_pose_jacobian_agree(kin, pose, rate):
    e = euler_rate_matrix(pose[4], pose[5])
    twist = np.concatenate([rate[:3], e @ rate[3:]])
    assert np.allclose(kin.twist_jacobian(pose) @ twist, kin.jacobian(pose) @ rate, atol=1e-14)


@settings(max_examples=50, deadline=None)
@given(poses, rates, rates)
def test_leg_acceleration_along_a_parabola(kin, pose, rate, acc):
    # X(t) = X0 + V t + A t^2 / 2: l_ddot(0) by central second differences of IK.
    h = 1e-4

    def lengths(t):
        return kin.leg_lengths(pose + rate * t + acc * t * t / 2)

    l, ld, ldd = kin.leg_motion(pose, rate, acc)
    assert np.allclose(ld, (lengths(h) - lengths(-h)) / (2 * h), atol=1e-7)
    assert np.allclose(ldd, (lengths(h) - 2 * lengths(0) + lengths(-h)) / h**2, atol=1e-5)


@settings(max_examples=50, deadline=None)
@given(poses, rates)
def test_velocity_forward_kinematics_inverts_j(kin, pose, rate):
    leg_rates = kin.jacobian(pose) @ rate
    assert np.allclose(kin.pose_rate(pose, leg_rates), rate, atol=1e-10)
