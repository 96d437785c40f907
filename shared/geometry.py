"""The geometry of the 6-6 platform in plain numpy, written once: rotation, legs, Jacobians.

This module imports nothing of the project (numpy only), so the config's validation, the
simulated board (and with it the DSP process) and the reference paths can use it without
loading numba. The compiled kernels (``shared.kinematics.kernels``) are the fast path of the
same formulas; tests hold them to this module.

Conventions (docs/kinematics.md): pose X = [x, y, z, alpha, beta, gamma] of O_u relative to
its neutral position (m, rad); R = Rz(gamma) Ry(beta) Rx(alpha); leg i runs from base joint
b_i to platform joint t + r_i, with t = [x, y, z0 + z] and r_i = R a_i:

    L_i = t + r_i - b_i,   l_i = |L_i|,   n_i = L_i / l_i
    l_dot_i = [n_i, r_i x n_i] . [v; omega]      (twist Jacobian J_t)
    omega = E(beta, gamma) [alpha_d, beta_d, gamma_d],   J = J_t blockdiag(I, E)

Functions take one pose (6,) or any stack of poses (..., 6) and answer with the same leading
dimensions. A ``layout`` is anything with ``base_joints_m`` (6, 3), ``platform_joints_m``
(6, 3) and ``neutral_height_m`` (``shared.config.Geometry`` is one).
"""

from __future__ import annotations

from typing import NamedTuple, Protocol

import numpy as np


class Layout(Protocol):
    """The joint layout of a machine, as this module reads it."""

    base_joints_m: np.ndarray      # (6, 3) b_i, base frame
    platform_joints_m: np.ndarray  # (6, 3) a_i, platform frame at O_u
    neutral_height_m: float        # z0, height of O_u above the base frame at neutral


class Legs(NamedTuple):
    """The legs of a pose (leading dimensions ``...`` those of the pose)."""

    rotation: np.ndarray    # (..., 3, 3) R
    position_m: np.ndarray  # (..., 3) t = [x, y, z0 + z], O_u in the base frame
    offsets_m: np.ndarray   # (..., 6, 3) r_i = R a_i, platform joint from O_u, base axes
    vectors_m: np.ndarray   # (..., 6, 3) L_i, base joint to platform joint
    lengths_m: np.ndarray   # (..., 6) l_i
    directions: np.ndarray  # (..., 6, 3) unit n_i


class LegRates(NamedTuple):
    """How the legs of a pose move under a platform twist."""

    joint_velocities_mps: np.ndarray  # (..., 6, 3) v + omega x r_i of each platform joint
    rates_mps: np.ndarray             # (..., 6) l_dot_i
    direction_rates: np.ndarray       # (..., 6, 3) n_dot_i, 1/s


def _poses(pose) -> np.ndarray:
    p = np.asarray(pose, dtype=float)
    if p.ndim == 0 or p.shape[-1] != 6:
        raise ValueError(f"pose array: found shape {p.shape}, expected (6,) or (..., 6)")
    return p


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b over the last axis (3,), broadcast; np.cross's result at a third of its cost."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def rotation_matrix(alpha, beta, gamma) -> np.ndarray:
    """R = Rz(gamma) Ry(beta) Rx(alpha), (..., 3, 3) for angles (rad) of any common shape."""
    a, b, g = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (alpha, beta, gamma)))
    ca, sa, cb, sb, cg, sg = np.cos(a), np.sin(a), np.cos(b), np.sin(b), np.cos(g), np.sin(g)
    out = np.empty(a.shape + (3, 3))
    out[..., 0, 0] = cg * cb
    out[..., 0, 1] = cg * sb * sa - sg * ca
    out[..., 0, 2] = cg * sb * ca + sg * sa
    out[..., 1, 0] = sg * cb
    out[..., 1, 1] = sg * sb * sa + cg * ca
    out[..., 1, 2] = sg * sb * ca - cg * sa
    out[..., 2, 0] = -sb
    out[..., 2, 1] = cb * sa
    out[..., 2, 2] = cb * ca
    return out


def euler_angles(rotation) -> np.ndarray:
    """[alpha, beta, gamma] (..., 3), rad, of rotation matrices (..., 3, 3): the inverse of
    ``rotation_matrix`` for |beta| < pi/2 and alpha, gamma in (-pi, pi]."""
    rot = np.asarray(rotation, dtype=float)
    if rot.shape == (3, 3):     # one matrix (the plant's truth, every tick): the same ufuncs
        r = rot.tolist()        # on floats (the same doubles), a few times cheaper than a stack
        sb = r[2][0]
        if abs(sb) > 1.0:       # np.clip's rounding guard; a NaN stays NaN, as in the stack
            sb = 1.0 if sb > 0 else -1.0
        return np.array([np.arctan2(r[2][1], r[2][2]), -np.arcsin(sb),
                         np.arctan2(r[1][0], r[0][0])])
    return np.stack([np.arctan2(rot[..., 2, 1], rot[..., 2, 2]),
                     -np.arcsin(np.clip(rot[..., 2, 0], -1.0, 1.0)),
                     np.arctan2(rot[..., 1, 0], rot[..., 0, 0])], axis=-1)


def euler_rate_matrix(beta, gamma) -> np.ndarray:
    """E (..., 3, 3) with omega = E [alpha_d, beta_d, gamma_d] in the base frame (alpha plays
    no part)."""
    b, g = np.broadcast_arrays(np.asarray(beta, dtype=float), np.asarray(gamma, dtype=float))
    cb, sb, cg, sg = np.cos(b), np.sin(b), np.cos(g), np.sin(g)
    out = np.zeros(b.shape + (3, 3))
    out[..., 0, 0] = cg * cb
    out[..., 0, 1] = -sg
    out[..., 1, 0] = sg * cb
    out[..., 1, 1] = cg
    out[..., 2, 0] = -sb
    out[..., 2, 2] = 1.0
    return out


def platform_twist(pose, pose_rate) -> np.ndarray:
    """[v; omega] (..., 6) of O_u (m/s, rad/s, base frame) from a pose and its rate (..., 6)."""
    p, rate = _poses(pose), _poses(pose_rate)
    omega = (euler_rate_matrix(p[..., 4], p[..., 5]) @ rate[..., 3:, None])[..., 0]
    return np.concatenate([np.broadcast_to(rate[..., :3], omega.shape), omega], axis=-1)


def legs(layout: Layout, pose) -> Legs:
    """Closed-form inverse kinematics with the leg vectors of pose(s) (..., 6)."""
    p = _poses(pose)
    rot = rotation_matrix(p[..., 3], p[..., 4], p[..., 5])
    offsets = np.asarray(layout.platform_joints_m, dtype=float) @ np.swapaxes(rot, -1, -2)
    t = p[..., :3] + np.array([0.0, 0.0, float(layout.neutral_height_m)])
    vectors = t[..., None, :] + offsets - np.asarray(layout.base_joints_m, dtype=float)
    lengths = np.linalg.norm(vectors, axis=-1)
    return Legs(rot, t, offsets, vectors, lengths, vectors / lengths[..., None])


def leg_lengths(layout: Layout, pose) -> np.ndarray:
    """Leg lengths l_i (..., 6), m, joint centre to joint centre, of pose(s) (..., 6)."""
    return legs(layout, pose).lengths_m


def leg_velocities(leg: Legs, twist) -> LegRates:
    """Platform joint velocities, leg rates and direction rates under twist(s) [v; omega]."""
    xi = np.asarray(twist, dtype=float)
    v_p = xi[..., None, :3] + _cross(xi[..., None, 3:], leg.offsets_m)
    rates = np.sum(v_p * leg.directions, axis=-1)
    n_dot = (v_p - rates[..., None] * leg.directions) / leg.lengths_m[..., None]
    return LegRates(v_p, rates, n_dot)


def twist_jacobian(offsets_m, directions) -> np.ndarray:
    """J_t (..., 6, 6), rows [n_i, r_i x n_i]: l_dot = J_t [v; omega]."""
    n = np.asarray(directions, dtype=float)
    return np.concatenate([n, _cross(np.asarray(offsets_m, dtype=float), n)], axis=-1)


def pose_jacobian(twist_jac, beta, gamma) -> np.ndarray:
    """J = J_t blockdiag(I, E(beta, gamma)) (..., 6, 6): l_dot = J X_dot."""
    jt = np.asarray(twist_jac, dtype=float)
    jac = jt.copy()
    jac[..., 3:] = jt[..., 3:] @ euler_rate_matrix(beta, gamma)
    return jac


def jacobian(layout: Layout, pose) -> np.ndarray:
    """J (..., 6, 6) of pose(s) (..., 6), the derivative of the leg lengths by the pose."""
    p = _poses(pose)
    leg = legs(layout, p)
    return pose_jacobian(twist_jacobian(leg.offsets_m, leg.directions), p[..., 4], p[..., 5])


def condition_number(jac) -> np.ndarray:
    """The condition measure of the machine: the 1-norm condition ||J||_1 ||J^-1||_1 of
    Jacobian(s) (..., 6, 6); inf where J is singular.

    One measure for all who judge a pose: the forward kinematics' singularity limit
    (``kinematics.fk_condition_limit``, computed there from the same Gauss-Jordan inverse
    that takes the Newton step), ``spm check`` and the config's checks.
    """
    return np.linalg.cond(np.asarray(jac, dtype=float), 1)


def outside_stroke(lengths_m, lmin_m: float, lmax_m: float, *, strict: bool = False):
    """Which legs (..., 6) lie outside the stroke [lmin_m, lmax_m] (NaN counts as outside);
    ``strict``: the ends themselves count as outside too."""
    l = np.asarray(lengths_m, dtype=float)
    inside = (lmin_m < l) & (l < lmax_m) if strict else (lmin_m <= l) & (l <= lmax_m)
    return ~inside


def neutral_directions(layout: Layout) -> np.ndarray:
    """Unit vectors n0_i (6, 3) from each base joint to its platform joint at neutral."""
    return legs(layout, np.zeros(6)).directions


def universal_joint_frames(layout: Layout) -> np.ndarray:
    """Frames of the legs' universal joints, (6, 3, 3): rows e1, e2, e3 of each leg (base
    frame, right-handed, e1 x e2 = e3), read-only.

    The convention shared by the dynamics model and the simulated plant: e3 = n0_i, the
    neutral leg direction (the cylinder's axis at neutral); e1 = e_z x n0_i / |e_z x n0_i|,
    the first hinge axis, horizontal and fixed in the base; e2 = n0_i x e1, the second hinge
    axis at neutral, carried by the first hinge. The cylinder cannot spin about its axis
    relative to this joint, so its axial angular velocity is theta1_d (e1 . n_i), zero only
    at neutral. With the hinge angles theta1 about e1, then theta2 about the carried axis,
    the leg direction is n = sin(t2) e1 - cos(t2) sin(t1) e2 + cos(t2) cos(t1) e3. (A
    vertical neutral leg, where e1 is undefined, is rejected by the config.)
    """
    n0 = neutral_directions(layout)
    e1 = _cross(np.array([0.0, 0.0, 1.0]), n0)
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    frames = np.stack([e1, _cross(n0, e1), n0], axis=1)
    frames.setflags(write=False)
    return frames


def universal_joint_angles(frames, directions, direction_rates):
    """Hinge angles and rates of the universal joints: (theta1, theta2, theta1_d, theta2_d),
    each (..., 6), rad and rad/s, from leg directions n_i and their rates (..., 6, 3).

    ``frames`` (6, 3, 3) from ``universal_joint_frames``. With u = [e1, e2, e3] . n
    (= [sin t2, -cos t2 sin t1, cos t2 cos t1]): theta2 = asin(u1), theta1 = atan2(-u2, u3).
    """
    f = np.asarray(frames, dtype=float)
    u = np.einsum("ikj,...ij->...ik", f, np.asarray(directions, dtype=float))
    ud = np.einsum("ikj,...ij->...ik", f, np.asarray(direction_rates, dtype=float))
    theta2 = np.arcsin(np.clip(u[..., 0], -1.0, 1.0))
    theta1 = np.arctan2(-u[..., 1], u[..., 2])
    theta1_d = (u[..., 1] * ud[..., 2] - ud[..., 1] * u[..., 2]) / (u[..., 1] ** 2
                                                                   + u[..., 2] ** 2)
    theta2_d = ud[..., 0] / np.cos(theta2)
    return theta1, theta2, theta1_d, theta2_d
