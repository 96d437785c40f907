"""Compiled kernels of the 6-6 platform's kinematics (numba, cached on disk).

Pose X = [x, y, z, alpha, beta, gamma] of O_u relative to neutral; R = Rz(gamma) Ry(beta)
Rx(alpha). Leg i runs from base joint b_i to platform joint p_i = t + R a_i, with
t = [x, y, z0 + z]. With L_i = p_i - b_i, l_i = |L_i| and n_i = L_i / l_i:

    l_dot_i = n_i . v + (r_i x n_i) . omega          (r_i = R a_i; twist Jacobian rows)
    omega   = E(beta, gamma) [alpha_d, beta_d, gamma_d]
    J       = J_twist blockdiag(I, E)                 (l_dot = J X_dot)

Every kernel writes its results into caller-owned arrays and allocates nothing: it reads
the machine from a model tuple (``LegGeometry``, ``FkSettings``) and works in a ``KinWork``
(see ``_tuples``). They are plain functions of their arguments (no state, no clock).

The entry points that Python calls (``call_*``) have one signature each: C-contiguous float64
arrays (inputs may be read-only), a model as the plain tuple of its fields, a work tuple as
its one flat buffer (see ``_tuples`` for why; they rebuild the named tuples, and the kernels
taking tuples are inlined). Each is compiled (or loaded from the cache) at its first call or
``numba_cache.load``, not at import (``numba_cache.entry``: a process compiles only what it
calls), and cannot compile again: a non-contiguous or float32 array is a TypeError, never a
compilation on the 1 ms path. ``rotation_into`` and ``euler_rate_into``, which compiled
code calls too, have eager signatures. The module is public so that
other compiled code (the dynamics, the PC cycle) can call them from inside numba; Python
callers use ``Kinematics`` and ``ForwardKinematics`` instead.
"""

from __future__ import annotations

import numpy as np
from numba import njit, types

from shared import numba_cache
from shared.kinematics._tuples import (
    FK_SETTINGS_TYPE,
    KIN_WORK_SIZE,
    LEG_GEOMETRY_TYPE,
    FkSettings,
    LegGeometry,
    kin_work_from,
)

numba_cache.install()  # before the first @njit: caches stamped with every kernel source

# Signature parts: C-contiguous float64; IN_* are inputs, which may also be read-only.
F8 = types.float64
VEC = types.Array(F8, 1, "C")
MAT = types.Array(F8, 2, "C")
IN_VEC = types.Array(F8, 1, "C", readonly=True)
IN_MAT = types.Array(F8, 2, "C", readonly=True)

CONVERGED = 0
ITERATION_LIMIT = 1
DIVERGED = 2
SINGULAR = 3
INVALID_INPUT = 4


@njit(types.void(F8, F8, F8, MAT), cache=True)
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


@njit(types.void(F8, F8, MAT), cache=True)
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


# Called with writable poses only (forward_into's own; the entry points copy their read-only
# inputs): a read-only one is another type, a second compile of it on a cold start.
@njit(cache=True)
def legs_into(pose, geo, rot, r, n, lengths):
    """Leg geometry at ``pose`` (6,): rot (3,3), r_i = R a_i (6,3), unit n_i (6,3), l_i (6,)."""
    rotation_into(pose[3], pose[4], pose[5], rot)
    base, plat = geo.base_m, geo.platform_m
    for i in range(6):
        s = 0.0
        for k in range(3):
            rk = rot[k, 0] * plat[i, 0] + rot[k, 1] * plat[i, 1] + rot[k, 2] * plat[i, 2]
            r[i, k] = rk
            lk = pose[k] + rk - base[i, k]
            if k == 2:
                lk += geo.z0_m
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


@njit(cache=True, inline="always")
def leg_motion_into(pose, rate, acc, geo, wk, l, ld, ldd):
    """Lengths, rates, accelerations of the legs (each (6,)); wk.jac, wk.jdot <- J, J_dot.

    l_dd = J X_dd + J_dot X_dot, with J_dot the exact time derivative of J along ``rate``.
    """
    r, n, e, edot, jac, jdot = wk.r, wk.n, wk.e, wk.edot, wk.jac, wk.jdot
    p = wk.scratch[0]            # a writable copy: legs_into's one signature (above)
    for k in range(6):
        p[k] = pose[k]
    legs_into(p, geo, wk.rot, r, n, l)
    euler_rate_into(pose[4], pose[5], e)
    euler_rate_dot_into(pose[4], pose[5], rate[4], rate[5], edot)
    jacobian_from_legs(r, n, e, jac)
    w0 = e[0, 0] * rate[3] + e[0, 1] * rate[4] + e[0, 2] * rate[5]
    w1 = e[1, 0] * rate[3] + e[1, 1] * rate[4] + e[1, 2] * rate[5]
    w2 = e[2, 0] * rate[3] + e[2, 1] * rate[4] + e[2, 2] * rate[5]
    for i in range(6):
        ldi = 0.0
        for k in range(6):
            ldi += jac[i, k] * rate[k]
        ld[i] = ldi
        rx, ry, rz = r[i, 0], r[i, 1], r[i, 2]
        nx, ny, nz = n[i, 0], n[i, 1], n[i, 2]
        # Velocities of the platform joint's offset (omega x r) and of the leg direction.
        rdx, rdy, rdz = w1 * rz - w2 * ry, w2 * rx - w0 * rz, w0 * ry - w1 * rx
        ndx = (rate[0] + rdx - nx * ldi) / l[i]
        ndy = (rate[1] + rdy - ny * ldi) / l[i]
        ndz = (rate[2] + rdz - nz * ldi) / l[i]
        jdot[i, 0], jdot[i, 1], jdot[i, 2] = ndx, ndy, ndz
        # d/dt (r x n) = r_dot x n + r x n_dot
        c0, c1, c2 = ry * nz - rz * ny, rz * nx - rx * nz, rx * ny - ry * nx
        cd0 = rdy * nz - rdz * ny + ry * ndz - rz * ndy
        cd1 = rdz * nx - rdx * nz + rz * ndx - rx * ndz
        cd2 = rdx * ny - rdy * nx + rx * ndy - ry * ndx
        for k in range(3):
            jdot[i, 3 + k] = (cd0 * e[0, k] + cd1 * e[1, k] + cd2 * e[2, k]
                              + c0 * edot[0, k] + c1 * edot[1, k] + c2 * edot[2, k])
        lddi = 0.0
        for k in range(6):
            lddi += jac[i, k] * acc[k] + jdot[i, k] * rate[k]
        ldd[i] = lddi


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


@njit(cache=True, inline="always")
def forward_into(la, guess, geo, fk, wk, pose, diag):
    """Newton-Raphson forward kinematics, eqs. (1)-(2): X <- X - [2 diag(l) J]^-1 (l^2 - la^2).

    la (6,) measured lengths (m); guess (6,) start pose; pose (6,) <- the solution (or the
    last iterate on failure). diag (3,) <- [iterations, residual_m, condition]. Returns a
    status code (CONVERGED ... INVALID_INPUT); DIVERGED when a step leaves a residual above
    fk.divergence_limit_m or anything is not finite. J is the derivative of l with respect
    to X itself (angles included), so each step is a true Newton step: convergence is
    quadratic. On CONVERGED, wk.rot, wk.r, wk.n, wk.l hold the legs at ``pose``.
    """
    diag[0] = 0.0
    diag[1] = np.nan
    diag[2] = np.nan
    # No bounds checks in compiled code: anything but six of each is refused here.
    if guess.shape[0] != 6 or pose.shape[0] != 6 or diag.shape[0] < 3:
        return INVALID_INPUT
    for k in range(6):
        pose[k] = guess[k]
    if la.shape[0] != 6:
        return INVALID_INPUT
    for i in range(6):
        # NaN fails both comparisons
        if not (geo.length_min_m <= la[i] <= geo.length_max_m) or not np.isfinite(guess[i]):
            return INVALID_INPUT
    rot, r, n, l, e, jac, inv = wk.rot, wk.r, wk.n, wk.l, wk.e, wk.jac, wk.inv
    it = 0
    while True:
        legs_into(pose, geo, rot, r, n, l)
        res = 0.0
        for i in range(6):
            res = max(res, abs(l[i] - la[i]))
        diag[0] = it
        diag[1] = res
        # A bad start may be far off; only a Newton step that lands further away diverges.
        if not np.isfinite(res) or (it > 0 and res > fk.divergence_limit_m):
            return DIVERGED
        if res < fk.tolerance_m:
            return CONVERGED
        if it >= fk.max_iterations:
            return ITERATION_LIMIT
        euler_rate_into(pose[4], pose[5], e)
        jacobian_from_legs(r, n, e, jac)
        ok = invert_into(jac, inv, wk.scratch)
        cond = norm1(jac) * norm1(inv) if ok else np.inf
        diag[2] = cond
        if not cond <= fk.condition_limit:
            return SINGULAR
        # [2 diag(l) J]^-1 (l^2 - la^2) = J^-1 [(l^2 - la^2) / (2 l)]
        for k in range(6):
            step = 0.0
            for i in range(6):
                step += inv[k, i] * (l[i] * l[i] - la[i] * la[i]) / (2.0 * l[i])
            pose[k] -= step
        it += 1


@njit(cache=True, inline="always")
def forward_warm_into(la, last, geo, fk, wk, pose, diag):
    """forward_into started at ``last`` (6,), which becomes ``pose`` if the solve converged.

    A failed solve leaves ``last`` alone, so one bad sample does not poison the next.
    """
    status = forward_into(la, last, geo, fk, wk, pose, diag)
    if status == CONVERGED:
        for k in range(6):
            last[k] = pose[k]
    return status


# -- entry points from Python: one signature each, plain model tuples, one work buffer -----


@numba_cache.entry(types.void(IN_VEC, LEG_GEOMETRY_TYPE, MAT, MAT, MAT, VEC))
def call_legs(pose, geo, rot, r, n, lengths):
    """legs_into for Python callers (``geo`` a plain LegGeometry tuple)."""
    p = np.empty(6)               # writable: legs_into's one signature (above)
    for k in range(6):
        p[k] = pose[k]
    legs_into(p, LegGeometry(*geo), rot, r, n, lengths)


@numba_cache.entry(types.void(IN_VEC, IN_VEC, IN_VEC, LEG_GEOMETRY_TYPE, VEC, VEC, VEC,
                               VEC))
def call_leg_motion(pose, rate, acc, geo, work, l, ld, ldd):
    """leg_motion_into; J and J_dot are left in the work buffer's ``jac``, ``jdot``."""
    leg_motion_into(pose, rate, acc, LegGeometry(*geo), kin_work_from(work), l, ld, ldd)


@numba_cache.entry(types.void(IN_MAT, IN_MAT, IN_MAT, LEG_GEOMETRY_TYPE, VEC, MAT, MAT,
                               MAT))
def call_leg_motion_batch(poses, rates, accs, geo, work, l, ld, ldd):
    """leg_motion_into over N samples: poses, rates, accs (N,6) -> l, ld, ldd (N,6)."""
    g, wk = LegGeometry(*geo), kin_work_from(work)
    for s in range(poses.shape[0]):
        leg_motion_into(poses[s], rates[s], accs[s], g, wk, l[s], ld[s], ldd[s])


@numba_cache.entry(types.void(IN_MAT, LEG_GEOMETRY_TYPE, VEC, MAT))
def call_lengths_batch(poses, geo, work, out):
    """Leg lengths (N,6) of poses (N,6)."""
    g, wk = LegGeometry(*geo), kin_work_from(work)
    p = wk.scratch[0]             # a writable pose: legs_into's one signature (above)
    for s in range(poses.shape[0]):
        for k in range(6):        # a loop: a slice assignment compiles numba's helpers
            p[k] = poses[s, k]
        legs_into(p, g, wk.rot, wk.r, wk.n, out[s])


@numba_cache.entry(types.int64(IN_VEC, IN_VEC, LEG_GEOMETRY_TYPE, FK_SETTINGS_TYPE, VEC, VEC,
                                VEC))
def call_forward(la, guess, geo, fk, work, pose, diag):
    """forward_into for Python callers; INVALID_INPUT if the work buffer is not its size."""
    if work.shape[0] != KIN_WORK_SIZE:
        return INVALID_INPUT
    return forward_into(la, guess, LegGeometry(*geo), FkSettings(*fk), kin_work_from(work),
                        pose, diag)


@numba_cache.entry(types.int64(IN_VEC, VEC, LEG_GEOMETRY_TYPE, FK_SETTINGS_TYPE, VEC, VEC,
                                VEC))
def call_forward_warm(la, last, geo, fk, work, pose, diag):
    """forward_warm_into for Python callers (the ForwardKinematics hot path)."""
    if work.shape[0] != KIN_WORK_SIZE:
        return INVALID_INPUT
    return forward_warm_into(la, last, LegGeometry(*geo), FkSettings(*fk),
                             kin_work_from(work), pose, diag)
