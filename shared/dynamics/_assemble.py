"""Compiled assembly of eq. (6): M(X), V(X, X_dot), G(X) and the direct inverse dynamics u.

With J_t the twist Jacobian (l_dot = J_t xi) and M_t the twist-space inertia of all bodies:

    M = J_t^-T M_t J_t^-1 + m_a I
    V = J_t^-T W(xi, 0, 0) - (M - m_a I) c_l + c l_dot       c_l = l_ddot at xid = 0
    G = J_t^-T W(0, 0, g)
    u = J_t^-T W(xi, xid, g) + m_a l_ddot + c l_dot           (the same force, directly)

W is the wrench of _kernels.wrench_into. Every kernel reads the machine from a ``DynModel``
and works in the caller's ``DynWork`` (``_tuples``), allocating nothing. ``mvg_at_state``
starts from a leg state already in the work tuple (the PC cycle's, left by the forward
kinematics); ``mvg_into`` computes that state from a pose first. The entry points have
one signature each, compiled at their first call (C-contiguous float64, see
shared.kinematics.kernels): a wrong layout or dtype is a TypeError, never a compilation.
"""

from __future__ import annotations

import numpy as np
from numba import njit, types

from shared import numba_cache
from shared.dynamics._kernels import (
    joint_frames_into,
    platform_twist,
    twist_jacobian_inverse,
    wrench_into,
)
from shared.dynamics._params import (
    COM_P,
    DAMPING,
    DIST_C,
    DIST_R,
    GRAVITY,
    INERTIA_C_A,
    INERTIA_C_T,
    INERTIA_P,
    INERTIA_R_A,
    INERTIA_R_T,
    MASS_A,
    MASS_C,
    MASS_P,
    MASS_R,
)
from shared.dynamics._tuples import (
    DYN_MODEL_TYPE,
    DYN_NARROW_ROWS,
    dyn_model_from,
    dyn_work_from,
)
from shared.kinematics.kernels import IN_MAT, IN_VEC, MAT, VEC, legs_into

numba_cache.install()  # before the first @njit (see shared.numba_cache)

MAT3 = types.Array(types.float64, 3, "C")


@njit(cache=True)
def _skew_into(x, y, z, out):
    out[0, 0], out[0, 1], out[0, 2] = 0.0, -z, y
    out[1, 0], out[1, 1], out[1, 2] = z, 0.0, -x
    out[2, 0], out[2, 1], out[2, 2] = -y, x, 0.0


@njit(cache=True)
def inertia_twist_into(prm, rot, r, n, l, a2, tan2, mt, tmp):
    """mt (6,6) <- M_t with T = 1/2 xi^T M_t xi for platform and legs (m_a not included).

    Platform: [[m I, -m [rho]x], [m [rho]x, I_w - m [rho]x^2]], rho = R c, I_w = R I R^T.
    Leg i: P_i^T Q_i P_i with P_i = [I, -[r_i]x] (v_p = P_i xi) and
    Q_i = m_r I + kappa_i (I - n n^T) + mu_i a2 a2^T,
    kappa_i = (m_c d_c^2 + m_r d_r^2 + I_t) / l^2 - 2 m_r d_r / l,  mu_i = I_a tan^2(theta2) / l^2.
    tmp (6,6) is scratch.
    """
    q, s, sk, iw = tmp[0:3, 0:3], tmp[3:6, 0:3], tmp[0:3, 3:6], tmp[3:6, 3:6]
    mp = prm[MASS_P]
    cx, cy, cz = prm[COM_P], prm[COM_P + 1], prm[COM_P + 2]
    for k in range(3):
        for j in range(3):  # iw = I R^T, then R iw
            iw[k, j] = (prm[INERTIA_P + 3 * k] * rot[j, 0] + prm[INERTIA_P + 3 * k + 1] * rot[j, 1]
                        + prm[INERTIA_P + 3 * k + 2] * rot[j, 2])
    for k in range(3):
        for j in range(3):
            q[k, j] = rot[k, 0] * iw[0, j] + rot[k, 1] * iw[1, j] + rot[k, 2] * iw[2, j]
    px = rot[0, 0] * cx + rot[0, 1] * cy + rot[0, 2] * cz
    py = rot[1, 0] * cx + rot[1, 1] * cy + rot[1, 2] * cz
    pz = rot[2, 0] * cx + rot[2, 1] * cy + rot[2, 2] * cz
    rr = px * px + py * py + pz * pz
    _skew_into(px, py, pz, sk)
    rho = (px, py, pz)
    for k in range(3):
        for j in range(3):
            mt[k, j] = mp if k == j else 0.0
            mt[k, 3 + j] = -mp * sk[k, j]
            mt[3 + k, j] = mp * sk[k, j]
            mt[3 + k, 3 + j] = q[k, j] + mp * ((rr if k == j else 0.0) - rho[k] * rho[j])
    mc, dc, mr, dr = prm[MASS_C], prm[DIST_C], prm[MASS_R], prm[DIST_R]
    it = prm[INERTIA_C_T] + prm[INERTIA_R_T]
    ia = prm[INERTIA_C_A] + prm[INERTIA_R_A]
    for i in range(6):
        li = l[i]
        kappa = (mc * dc * dc + mr * dr * dr + it) / (li * li) - 2.0 * mr * dr / li
        mu = ia * tan2[i] * tan2[i] / (li * li)
        for k in range(3):
            for j in range(3):
                q[k, j] = ((mr + kappa if k == j else 0.0) - kappa * n[i, k] * n[i, j]
                           + mu * a2[i, k] * a2[i, j])
        _skew_into(r[i, 0], r[i, 1], r[i, 2], sk)
        for k in range(3):  # s = Q [r]x
            for j in range(3):
                s[k, j] = q[k, 0] * sk[0, j] + q[k, 1] * sk[1, j] + q[k, 2] * sk[2, j]
        for k in range(3):
            for j in range(3):
                mt[k, j] += q[k, j]
                mt[k, 3 + j] -= s[k, j]
                mt[3 + k, j] -= s[j, k]  # [r]x Q = -(Q [r]x)^T
                mt[3 + k, 3 + j] -= sk[k, 0] * s[0, j] + sk[k, 1] * s[1, j] + sk[k, 2] * s[2, j]


@njit(cache=True, inline="always")
def legs_state_into(pose, model, wk):
    """The leg state at ``pose`` into wk: R, r, n, l, the joints' a2, w, tan2, J_t, J_t^-1.

    False (the state unusable) at an exactly singular pose.
    """
    kin = wk.kin
    p = kin.scratch[0]       # a writable copy: legs_into's one signature (the entry points'
    for k in range(6):       # poses are read-only; the FK's scratch is free here)
        p[k] = pose[k]
    legs_into(p, model.geometry, kin.rot, kin.r, kin.n, kin.l)
    joint_frames_into(kin.n, model.frames, wk.a2, wk.w, wk.tan2)
    return twist_jacobian_inverse(kin.r, kin.n, wk.jt, wk.jinv, wk.scratch)


@njit(cache=True, inline="always")
def mvg_at_state(model, wk, m_out, v_out, g_out):
    """M (6,6), V (6,), G (6,) from the leg state and the twist wk.xi already in ``wk``."""
    prm, frames = model.prm, model.frames
    kin = wk.kin
    rot, r, n, l = kin.rot, kin.r, kin.n, kin.l
    a2, w, tan2, jinv, scratch = wk.a2, wk.w, wk.tan2, wk.jinv, wk.scratch
    zero, wr, ld, ldd = wk.zero, wk.wr, wk.ld, wk.ldd
    zero[:] = 0.0
    # G = J_t^-T W(0, 0, g)
    wrench_into(prm, rot, r, n, l, frames, a2, w, tan2, zero, zero, prm[GRAVITY], wr, ld, ldd)
    for j in range(6):
        acc = 0.0
        for k in range(6):
            acc += jinv[k, j] * wr[k]
        g_out[j] = acc
    # M_p = J_t^-T M_t J_t^-1
    mt = wk.mt
    inertia_twist_into(prm, rot, r, n, l, a2, tan2, mt, wk.tmp)
    for k in range(6):
        for j in range(6):
            acc = 0.0
            for m in range(6):
                acc += mt[k, m] * jinv[m, j]
            scratch[k, j] = acc
    for k in range(6):
        for j in range(6):
            acc = 0.0
            for m in range(6):
                acc += jinv[m, k] * scratch[m, j]
            m_out[k, j] = acc
    # V = J_t^-T W(xi, 0, 0) - M_p c_l + c l_dot  (ldd <- c_l, ld <- l_dot)
    wrench_into(prm, rot, r, n, l, frames, a2, w, tan2, wk.xi, zero, 0.0, wr, ld, ldd)
    for j in range(6):
        acc = prm[DAMPING] * ld[j]
        for k in range(6):
            acc += jinv[k, j] * wr[k] - m_out[j, k] * ldd[k]
        v_out[j] = acc
    for j in range(6):
        m_out[j, j] += prm[MASS_A]


@njit(cache=True)
def _mvg_nan(m_out, v_out, g_out):
    m_out[:, :] = np.nan
    v_out[:] = np.nan
    g_out[:] = np.nan


@njit(cache=True, inline="always")
def mvg_into(pose, rate, model, wk, m_out, v_out, g_out):
    """M (6,6), V (6,), G (6,) of eq. (6) at (X, X_dot); False (and NaNs) at a singular pose."""
    if not legs_state_into(pose, model, wk):
        _mvg_nan(m_out, v_out, g_out)
        return False
    wk.zero[:] = 0.0
    platform_twist(pose, rate, wk.zero, wk.kin.e, wk.kin.edot, wk.xi, wk.xid)
    mvg_at_state(model, wk, m_out, v_out, g_out)
    return True


@njit(cache=True, inline="always")
def forces_into(pose, rate, acc, model, wk, u_out):
    """u (6,) = the six actuator forces for (X, X_dot, X_ddot); False (NaNs) if singular."""
    if not legs_state_into(pose, model, wk):
        u_out[:] = np.nan
        return False
    kin, prm = wk.kin, model.prm
    platform_twist(pose, rate, acc, kin.e, kin.edot, wk.xi, wk.xid)
    wrench_into(prm, kin.rot, kin.r, kin.n, kin.l, model.frames, wk.a2, wk.w, wk.tan2, wk.xi,
                wk.xid, prm[GRAVITY], wk.wr, wk.ld, wk.ldd)
    jinv, wr, ld, ldd = wk.jinv, wk.wr, wk.ld, wk.ldd
    for j in range(6):
        f = prm[MASS_A] * ldd[j] + prm[DAMPING] * ld[j]
        for k in range(6):
            f += jinv[k, j] * wr[k]
        u_out[j] = f
    return True


# -- entry points from Python: one signature each, the plain model tuple, one work buffer --


@numba_cache.entry(types.boolean(IN_VEC, IN_VEC, DYN_MODEL_TYPE, VEC, MAT, VEC, VEC))
def call_mvg(pose, rate, model, work, m_out, v_out, g_out):
    """mvg_into for Python callers (``model`` from dyn_model_args, ``work`` a dyn buffer)."""
    return mvg_into(pose, rate, dyn_model_from(model), dyn_work_from(work, DYN_NARROW_ROWS),
                    m_out, v_out, g_out)


@numba_cache.entry(types.boolean(IN_VEC, IN_VEC, IN_VEC, DYN_MODEL_TYPE, VEC, VEC))
def call_forces(pose, rate, acc, model, work, u_out):
    """forces_into for Python callers."""
    return forces_into(pose, rate, acc, dyn_model_from(model),
                       dyn_work_from(work, DYN_NARROW_ROWS), u_out)


@numba_cache.entry(types.int64(IN_MAT, IN_MAT, IN_MAT, DYN_MODEL_TYPE, VEC, MAT))
def call_forces_batch(poses, rates, accs, model, work, u_out):
    """forces_into over N samples, (N,6) each; returns how many samples were singular."""
    m, wk = dyn_model_from(model), dyn_work_from(work, DYN_NARROW_ROWS)
    bad = 0
    for s in range(poses.shape[0]):
        if not forces_into(poses[s], rates[s], accs[s], m, wk, u_out[s]):
            bad += 1
    return bad


@numba_cache.entry(types.int64(IN_MAT, IN_MAT, DYN_MODEL_TYPE, VEC, MAT3, MAT, MAT))
def call_mvg_batch(poses, rates, model, work, m_out, v_out, g_out):
    """mvg_into over N samples: M (N,6,6), V, G (N,6); returns how many were singular."""
    m, wk = dyn_model_from(model), dyn_work_from(work, DYN_NARROW_ROWS)
    bad = 0
    for s in range(poses.shape[0]):
        if not mvg_into(poses[s], rates[s], m, wk, m_out[s], v_out[s], g_out[s]):
            bad += 1
    return bad
