"""Compiled kernels of the 6-6 platform's kinematics (numba, cached on disk).

Pose X = [x, y, z, alpha, beta, gamma] of O_u relative to neutral; R = Rz(gamma) Ry(beta)
Rx(alpha). Leg i runs from base joint b_i to platform joint p_i = t + R a_i, with
t = [x, y, z0 + z]. With L_i = p_i - b_i, l_i = |L_i| and n_i = L_i / l_i:

    l_dot_i = n_i . v + (r_i x n_i) . omega          (r_i = R a_i; twist Jacobian rows)
    omega   = E(beta, gamma) [alpha_d, beta_d, gamma_d]
    J       = J_twist blockdiag(I, E)                 (l_dot = J X_dot)

Every kernel writes its results into caller-owned arrays; the larger ones (forward_into,
leg_motion_into) take a few small scratch arrays of their own per call (a fraction of a
microsecond, no Python objects). They are plain functions of their arguments (no state, no
clock). The module is public so that other
compiled code (the dynamics model's kernels) can call them from inside numba; Python callers
use ``Kinematics`` and ``ForwardKinematics`` instead.
"""

from __future__ import annotations

import numpy as np
from numba import njit

CONVERGED = 0
ITERATION_LIMIT = 1
DIVERGED = 2
SINGULAR = 3
INVALID_INPUT = 4


@njit(cache=True, fastmath=False)
def rotation_into(alpha, beta, gamma, out):
    """out (3, 3) <- Rz(gamma) Ry(beta) Rx(alpha)."""
    ca, sa = np.cos(alpha), np.sin(alpha)
    cb, sb = np.cos(beta), np.sin(beta)
    cg, sg = np.cos(gamma), np.sin(gamma)
    out[0, 0] = cg * cb
    out[0, 1] = cg * sb * sa - sg * ca
    out[0, 2] = cg * sb * ca + sg * sa
    out[1, 0] = sg * cb
    out[1, 1] = sg * sb * sa + cg * ca
    out[1, 2] = sg * sb * ca - cg * sa
    out[2, 0] = -sb
    out[2, 1] = cb * sa
    out[2, 2] = cb * ca


@njit(cache=True)
def euler_rate_into(beta, gamma, out):
    """out (3, 3) <- E with omega = E [alpha_d, beta_d, gamma_d] (base frame, rad/s)."""
    cb, sb = np.cos(beta), np.sin(beta)
    cg, sg = np.cos(gamma), np.sin(gamma)
    out[0, 0] = cg * cb
    out[0, 1] = -sg
    out[0, 2] = 0.0
    out[1, 0] = sg * cb
    out[1, 1] = cg
    out[1, 2] = 0.0
    out[2, 0] = -sb
    out[2, 1] = 0.0
    out[2, 2] = 1.0


@njit(cache=True)
def euler_rate_dot_into(beta, gamma, beta_d, gamma_d, out):
    """out (3, 3) <- dE/dt for angle rates beta_d, gamma_d (rad/s)."""
    cb, sb = np.cos(beta), np.sin(beta)
    cg, sg = np.cos(gamma), np.sin(gamma)
    out[0, 0] = -sg * cb * gamma_d - cg * sb * beta_d
    out[0, 1] = -cg * gamma_d
    out[0, 2] = 0.0
    out[1, 0] = cg * cb * gamma_d - sg * sb * beta_d
    out[1, 1] = -sg * gamma_d
    out[1, 2] = 0.0
    out[2, 0] = -cb * beta_d
    out[2, 1] = 0.0
    out[2, 2] = 0.0


@njit(cache=True)
def legs_into(pose, base, plat, z0, rot, r, n, lengths):
    """Leg geometry at ``pose`` (6,): rot (3,3), r_i = R a_i (6,3), unit n_i (6,3), l_i (6,)."""
    rotation_into(pose[3], pose[4], pose[5], rot)
    for i in range(6):
        s = 0.0
        for k in range(3):
            rk = rot[k, 0] * plat[i, 0] + rot[k, 1] * plat[i, 1] + rot[k, 2] * plat[i, 2]
            r[i, k] = rk
            lk = pose[k] + rk - base[i, k]
            if k == 2:
                lk += z0
            n[i, k] = lk
            s += lk * lk
        length = np.sqrt(s)
        lengths[i] = length
        for k in range(3):
            n[i, k] /= length


@njit(cache=True)
def jacobian_from_legs(r, n, e, jac):
    """jac (6,6) <- rows [n_i, (r_i x n_i)^T E] from the outputs of legs_into and E."""
    for i in range(6):
        c0 = r[i, 1] * n[i, 2] - r[i, 2] * n[i, 1]
        c1 = r[i, 2] * n[i, 0] - r[i, 0] * n[i, 2]
        c2 = r[i, 0] * n[i, 1] - r[i, 1] * n[i, 0]
        for k in range(3):
            jac[i, k] = n[i, k]
            jac[i, 3 + k] = c0 * e[0, k] + c1 * e[1, k] + c2 * e[2, k]


@njit(cache=True)
def leg_motion_into(pose, rate, acc, base, plat, z0, l, ld, ldd, jac, jdot):
    """Lengths, rates, accelerations of the legs (each (6,)); J and J_dot (6,6) of the pose.

    l_dd = J X_dd + J_dot X_dot, with J_dot the exact time derivative of J along ``rate``.
    """
    rot = np.empty((3, 3))
    r = np.empty((6, 3))
    n = np.empty((6, 3))
    e = np.empty((3, 3))
    edot = np.empty((3, 3))
    legs_into(pose, base, plat, z0, rot, r, n, l)
    euler_rate_into(pose[4], pose[5], e)
    euler_rate_dot_into(pose[4], pose[5], rate[4], rate[5], edot)
    jacobian_from_legs(r, n, e, jac)
    w = e @ rate[3:]
    for i in range(6):
        ld[i] = 0.0
        for k in range(6):
            ld[i] += jac[i, k] * rate[k]
        # Velocities of the platform joint: v + omega x r, and of the leg direction.
        rd = np.empty(3)
        rd[0] = w[1] * r[i, 2] - w[2] * r[i, 1]
        rd[1] = w[2] * r[i, 0] - w[0] * r[i, 2]
        rd[2] = w[0] * r[i, 1] - w[1] * r[i, 0]
        nd = np.empty(3)
        for k in range(3):
            nd[k] = (rate[k] + rd[k] - n[i, k] * ld[i]) / l[i]
        # d/dt (r x n) = r_dot x n + r x n_dot
        c = np.empty(3)
        c[0] = r[i, 1] * n[i, 2] - r[i, 2] * n[i, 1]
        c[1] = r[i, 2] * n[i, 0] - r[i, 0] * n[i, 2]
        c[2] = r[i, 0] * n[i, 1] - r[i, 1] * n[i, 0]
        cd = np.empty(3)
        cd[0] = rd[1] * n[i, 2] - rd[2] * n[i, 1] + r[i, 1] * nd[2] - r[i, 2] * nd[1]
        cd[1] = rd[2] * n[i, 0] - rd[0] * n[i, 2] + r[i, 2] * nd[0] - r[i, 0] * nd[2]
        cd[2] = rd[0] * n[i, 1] - rd[1] * n[i, 0] + r[i, 0] * nd[1] - r[i, 1] * nd[0]
        for k in range(3):
            jdot[i, k] = nd[k]
            jdot[i, 3 + k] = (cd[0] * e[0, k] + cd[1] * e[1, k] + cd[2] * e[2, k]
                              + c[0] * edot[0, k] + c[1] * edot[1, k] + c[2] * edot[2, k])
        ldd[i] = 0.0
        for k in range(6):
            ldd[i] += jac[i, k] * acc[k] + jdot[i, k] * rate[k]


@njit(cache=True)
def leg_motion_batch(poses, rates, accs, base, plat, z0, l, ld, ldd):
    """leg_motion_into over N samples: poses, rates, accs (N,6) -> l, ld, ldd (N,6)."""
    jac = np.empty((6, 6))
    jdot = np.empty((6, 6))
    for s in range(poses.shape[0]):
        leg_motion_into(poses[s], rates[s], accs[s], base, plat, z0, l[s], ld[s], ldd[s], jac, jdot)


@njit(cache=True)
def lengths_batch(poses, base, plat, z0, out):
    """Leg lengths (N,6) of poses (N,6)."""
    rot = np.empty((3, 3))
    r = np.empty((6, 3))
    n = np.empty((6, 3))
    for s in range(poses.shape[0]):
        legs_into(poses[s], base, plat, z0, rot, r, n, out[s])


@njit(cache=True)
def invert_into(a, inv, work):
    """inv (6,6) <- a^-1 by Gauss-Jordan with partial pivoting; False if a pivot is zero."""
    m = a.shape[0]
    for i in range(m):
        for j in range(m):
            work[i, j] = a[i, j]
            inv[i, j] = 1.0 if i == j else 0.0
    for col in range(m):
        piv = col
        big = abs(work[col, col])
        for row in range(col + 1, m):
            if abs(work[row, col]) > big:
                big = abs(work[row, col])
                piv = row
        if big == 0.0 or not np.isfinite(big):
            return False
        if piv != col:
            for j in range(m):
                work[col, j], work[piv, j] = work[piv, j], work[col, j]
                inv[col, j], inv[piv, j] = inv[piv, j], inv[col, j]
        d = 1.0 / work[col, col]
        for j in range(m):
            work[col, j] *= d
            inv[col, j] *= d
        for row in range(m):
            if row != col:
                f = work[row, col]
                if f != 0.0:
                    for j in range(m):
                        work[row, j] -= f * work[col, j]
                        inv[row, j] -= f * inv[col, j]
    return True


@njit(cache=True)
def norm1(a):
    """Largest absolute column sum (the matrix 1-norm)."""
    best = 0.0
    for j in range(a.shape[1]):
        s = 0.0
        for i in range(a.shape[0]):
            s += abs(a[i, j])
        best = max(best, s)
    return best


@njit(cache=True)
def forward_into(la, guess, base, plat, z0, lmin, lmax, tol, max_iter, div_limit, cond_limit,
                 pose, diag):
    """Newton-Raphson forward kinematics, eqs. (1)-(2): X <- X - [2 diag(l) J]^-1 (l^2 - la^2).

    la (6,) measured lengths (m); guess (6,) start pose; pose (6,) <- the solution (or the
    last iterate on failure). diag (3,) <- [iterations, residual_m, condition]. Returns a
    status code (CONVERGED ... INVALID_INPUT); DIVERGED when a step leaves a residual above
    div_limit or anything is not finite. J is the derivative of l with respect to X
    itself (angles included), so each step is a true Newton step: convergence is quadratic.
    """
    for k in range(6):
        pose[k] = guess[k]
    diag[0] = 0.0
    diag[1] = np.nan
    diag[2] = np.nan
    for i in range(6):
        if not (lmin <= la[i] <= lmax) or not np.isfinite(guess[i]):  # NaN fails both
            return INVALID_INPUT
    rot = np.empty((3, 3))
    r = np.empty((6, 3))
    n = np.empty((6, 3))
    e = np.empty((3, 3))
    jac = np.empty((6, 6))
    inv = np.empty((6, 6))
    work = np.empty((6, 6))
    l = np.empty(6)
    it = 0
    while True:
        legs_into(pose, base, plat, z0, rot, r, n, l)
        res = 0.0
        for i in range(6):
            res = max(res, abs(l[i] - la[i]))
        diag[0] = it
        diag[1] = res
        # A bad start may be far off; only a Newton step that lands further away diverges.
        if not np.isfinite(res) or (it > 0 and res > div_limit):
            return DIVERGED
        if res < tol:
            return CONVERGED
        if it >= max_iter:
            return ITERATION_LIMIT
        euler_rate_into(pose[4], pose[5], e)
        jacobian_from_legs(r, n, e, jac)
        ok = invert_into(jac, inv, work)
        cond = norm1(jac) * norm1(inv) if ok else np.inf
        diag[2] = cond
        if not cond <= cond_limit:
            return SINGULAR
        # [2 diag(l) J]^-1 (l^2 - la^2) = J^-1 [(l^2 - la^2) / (2 l)]
        for k in range(6):
            step = 0.0
            for i in range(6):
                step += inv[k, i] * (l[i] * l[i] - la[i] * la[i]) / (2.0 * l[i])
            pose[k] -= step
        it += 1
