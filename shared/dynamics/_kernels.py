"""Compiled kernels of the inverse dynamics (numba, cached on disk); derivation in docs/dynamics.md.

Notation (base frame): platform twist xi = [v; omega] of O_u, its derivative xid = [a; alpha];
leg i has r_i = R a_i, unit n_i, length l_i, platform-joint velocity v_p = v + omega x r_i and
acceleration a_p = a + alpha x r_i + omega x (omega x r_i). The universal joint's frame
(e1, e2, e3) and the carried second axis a2, with w = e1 x a2 and n . w = cos(theta2):

    n_dot   = (v_p - n l_dot) / l                 l_dot = n . v_p
    omega_c = n x n_dot + s n,   s = -((n x n_dot) . w) / (n . w)     (omega_c . w = 0)
    n_ddot  = (a_p - n l_ddot - 2 l_dot n_dot) / l,   l_ddot = n . a_p + l |n_dot|^2
    alpha_c = n x q + sigma n,   q = n_ddot - omega_c x n_dot,
              sigma = (theta1_d theta2_d - (n x q) . w) / (n . w)     (alpha_c . w = th1d th2d)

Every body's inertia-minus-gravity force is carried to the platform twist by virtual power
(the wrench W); J_t^T u_p = W, so u_p = J_t^-T W. Kernels write into caller-owned arrays,
allocate nothing, read no clock.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from shared import numba_cache
from shared.dynamics._params import (
    COM_P,
    DIST_C,
    DIST_R,
    INERTIA_C_A,
    INERTIA_C_T,
    INERTIA_P,
    INERTIA_R_A,
    INERTIA_R_T,
    MASS_C,
    MASS_P,
    MASS_R,
)
from shared.kinematics import kernels as kk

numba_cache.install()  # before the first @njit (see shared.numba_cache)


@njit(cache=True, inline="always")
def _cross(ax, ay, az, bx, by, bz):
    return ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx


@njit(cache=True, inline="always")
def joint_frames_into(n, frames, a2, w, tan2):
    """Each universal joint at leg directions n (6,3): carried axis a2_i, w_i = e1 x a2_i
    (6,3) and tan(theta2_i) (6,)."""
    for i in range(6):
        n1 = n[i, 0] * frames[i, 0, 0] + n[i, 1] * frames[i, 0, 1] + n[i, 2] * frames[i, 0, 2]
        n2 = n[i, 0] * frames[i, 1, 0] + n[i, 1] * frames[i, 1, 1] + n[i, 2] * frames[i, 1, 2]
        n3 = n[i, 0] * frames[i, 2, 0] + n[i, 1] * frames[i, 2, 1] + n[i, 2] * frames[i, 2, 2]
        c2 = np.sqrt(n2 * n2 + n3 * n3)  # cos(theta2) > 0 away from the joint's singularity
        tan2[i] = n1 / c2
        for k in range(3):
            a2[i, k] = (n3 * frames[i, 1, k] - n2 * frames[i, 2, k]) / c2
            w[i, k] = (n2 * frames[i, 1, k] + n3 * frames[i, 2, k]) / c2


@njit(cache=True, inline="always")
def twist_jacobian_inverse(r, n, jt, jinv, scratch):
    """jt (6,6) <- rows [n_i, r_i x n_i]; jinv <- jt^-1. False at an exactly singular pose."""
    for i in range(6):
        c0, c1, c2 = _cross(r[i, 0], r[i, 1], r[i, 2], n[i, 0], n[i, 1], n[i, 2])
        jt[i, 0], jt[i, 1], jt[i, 2] = n[i, 0], n[i, 1], n[i, 2]
        jt[i, 3], jt[i, 4], jt[i, 5] = c0, c1, c2
    return kk.invert_into(jt, jinv, scratch)


@njit(cache=True, inline="always")
def platform_twist(pose, rate, acc, e, edot, xi, xid):
    """xi = [v; E theta_d], xid = [a; E theta_dd + E_dot theta_d] from the pose derivatives."""
    kk.euler_rate_into(pose[4], pose[5], e)
    kk.euler_rate_dot_into(pose[4], pose[5], rate[4], rate[5], edot)
    for k in range(3):
        xi[k] = rate[k]
        xid[k] = acc[k]
        xi[3 + k] = e[k, 0] * rate[3] + e[k, 1] * rate[4] + e[k, 2] * rate[5]
        xid[3 + k] = (e[k, 0] * acc[3] + e[k, 1] * acc[4] + e[k, 2] * acc[5]
                      + edot[k, 0] * rate[3] + edot[k, 1] * rate[4] + edot[k, 2] * rate[5])


@njit(cache=True)
def _rotate_inertia(rot, inertia, x, y, z):
    """(R I R^T) [x, y, z]."""
    bx = rot[0, 0] * x + rot[1, 0] * y + rot[2, 0] * z
    by = rot[0, 1] * x + rot[1, 1] * y + rot[2, 1] * z
    bz = rot[0, 2] * x + rot[1, 2] * y + rot[2, 2] * z
    cx = inertia[0] * bx + inertia[1] * by + inertia[2] * bz
    cy = inertia[3] * bx + inertia[4] * by + inertia[5] * bz
    cz = inertia[6] * bx + inertia[7] * by + inertia[8] * bz
    return (rot[0, 0] * cx + rot[0, 1] * cy + rot[0, 2] * cz,
            rot[1, 0] * cx + rot[1, 1] * cy + rot[1, 2] * cz,
            rot[2, 0] * cx + rot[2, 1] * cy + rot[2, 2] * cz)


@njit(cache=True)
def wrench_into(prm, rot, r, n, l, frames, a2, w, tan2, xi, xid, g, out, ld, ldd):
    """out (6,) <- W = sum_b A_b^T [m_b (a_b + g e_z); I_b alpha_b + omega_b x I_b omega_b].

    W is the generalised force on the platform twist that every body's motion needs
    (J_t^T u_p = W); ld, ldd (6,) <- the legs' l_dot and l_ddot of this motion.
    """
    vx, vy, vz, ox, oy, oz = xi[0], xi[1], xi[2], xi[3], xi[4], xi[5]
    ax, ay, az, bx, by, bz = xid[0], xid[1], xid[2], xid[3], xid[4], xid[5]
    inertia = prm[INERTIA_P:INERTIA_P + 9]
    # Platform: COM at rho = R c; a_c = a + alpha x rho + omega x (omega x rho).
    mp = prm[MASS_P]
    px = rot[0, 0] * prm[COM_P] + rot[0, 1] * prm[COM_P + 1] + rot[0, 2] * prm[COM_P + 2]
    py = rot[1, 0] * prm[COM_P] + rot[1, 1] * prm[COM_P + 1] + rot[1, 2] * prm[COM_P + 2]
    pz = rot[2, 0] * prm[COM_P] + rot[2, 1] * prm[COM_P + 1] + rot[2, 2] * prm[COM_P + 2]
    t0, t1, t2 = _cross(ox, oy, oz, px, py, pz)
    u0, u1, u2 = _cross(ox, oy, oz, t0, t1, t2)
    s0, s1, s2 = _cross(bx, by, bz, px, py, pz)
    fx, fy, fz = mp * (ax + s0 + u0), mp * (ay + s1 + u1), mp * (az + s2 + u2 + g)
    h0, h1, h2 = _rotate_inertia(rot, inertia, ox, oy, oz)
    q0, q1, q2 = _cross(ox, oy, oz, h0, h1, h2)
    i0, i1, i2 = _rotate_inertia(rot, inertia, bx, by, bz)
    m0, m1, m2 = _cross(px, py, pz, fx, fy, fz)
    out[0], out[1], out[2] = fx, fy, fz
    out[3], out[4], out[5] = m0 + i0 + q0, m1 + i1 + q1, m2 + i2 + q2
    # Legs.
    mc, dc, mr, dr = prm[MASS_C], prm[DIST_C], prm[MASS_R], prm[DIST_R]
    it = prm[INERTIA_C_T] + prm[INERTIA_R_T]
    ia = prm[INERTIA_C_A] + prm[INERTIA_R_A]
    for i in range(6):
        rx, ry, rz = r[i, 0], r[i, 1], r[i, 2]
        nx, ny, nz = n[i, 0], n[i, 1], n[i, 2]
        wx, wy, wz = w[i, 0], w[i, 1], w[i, 2]
        li = l[i]
        t0, t1, t2 = _cross(ox, oy, oz, rx, ry, rz)
        vpx, vpy, vpz = vx + t0, vy + t1, vz + t2
        u0, u1, u2 = _cross(ox, oy, oz, t0, t1, t2)
        s0, s1, s2 = _cross(bx, by, bz, rx, ry, rz)
        apx, apy, apz = ax + s0 + u0, ay + s1 + u1, az + s2 + u2
        ldi = nx * vpx + ny * vpy + nz * vpz
        ndx, ndy, ndz = (vpx - nx * ldi) / li, (vpy - ny * ldi) / li, (vpz - nz * ldi) / li
        nw = nx * wx + ny * wy + nz * wz
        c0, c1, c2 = _cross(nx, ny, nz, ndx, ndy, ndz)
        sp = -(c0 * wx + c1 * wy + c2 * wz) / nw
        wcx, wcy, wcz = c0 + sp * nx, c1 + sp * ny, c2 + sp * nz
        lddi = nx * apx + ny * apy + nz * apz + li * (ndx * ndx + ndy * ndy + ndz * ndz)
        nddx = (apx - nx * lddi - 2.0 * ldi * ndx) / li
        nddy = (apy - ny * lddi - 2.0 * ldi * ndy) / li
        nddz = (apz - nz * lddi - 2.0 * ldi * ndz) / li
        k0, k1, k2 = _cross(wcx, wcy, wcz, ndx, ndy, ndz)
        e0, e1, e2 = _cross(nx, ny, nz, nddx - k0, nddy - k1, nddz - k2)
        th1d = wcx * frames[i, 0, 0] + wcy * frames[i, 0, 1] + wcz * frames[i, 0, 2]
        th2d = wcx * a2[i, 0] + wcy * a2[i, 1] + wcz * a2[i, 2]
        sg = (th1d * th2d - (e0 * wx + e1 * wy + e2 * wz)) / nw
        acx, acy, acz = e0 + sg * nx, e1 + sg * ny, e2 + sg * nz
        # Cylinder and rod COM forces; their common angular motion's torque (axisymmetric).
        fcx, fcy, fcz = mc * dc * nddx, mc * dc * nddy, mc * (dc * nddz + g)
        frx, fry, frz = mr * (apx - dr * nddx), mr * (apy - dr * nddy), mr * (apz - dr * nddz + g)
        na = nx * acx + ny * acy + nz * acz
        nwc = nx * wcx + ny * wcy + nz * wcz
        y0, y1, y2 = _cross(wcx, wcy, wcz, nx, ny, nz)
        d = ia - it
        tx = it * acx + d * (na * nx + nwc * y0)
        ty = it * acy + d * (na * ny + nwc * y1)
        tz = it * acz + d * (na * nz + nwc * y2)
        # Equivalent force at the platform joint: (dc/l) Pn Fc + Fr - (dr/l) Pn Fr + K^T tau / l.
        nfc = nx * fcx + ny * fcy + nz * fcz
        nfr = nx * frx + ny * fry + nz * frz
        z0_, z1_, z2_ = _cross(tx, ty, tz, nx, ny, nz)
        ta = tan2[i] * (nx * tx + ny * ty + nz * tz)
        gx = (dc * (fcx - nx * nfc) - dr * (frx - nx * nfr) + z0_ - ta * a2[i, 0]) / li + frx
        gy = (dc * (fcy - ny * nfc) - dr * (fry - ny * nfr) + z1_ - ta * a2[i, 1]) / li + fry
        gz = (dc * (fcz - nz * nfc) - dr * (frz - nz * nfr) + z2_ - ta * a2[i, 2]) / li + frz
        m0, m1, m2 = _cross(rx, ry, rz, gx, gy, gz)
        out[0] += gx
        out[1] += gy
        out[2] += gz
        out[3] += m0
        out[4] += m1
        out[5] += m2
        ld[i] = ldi
        ldd[i] = lddi
