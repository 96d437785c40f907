"""The PC cycle as one compiled call: feedback -> warm NR FK -> X_dot -> M, V, G -> record.

The forward kinematics leave the leg state at the solution (R, r_i, n_i, l_i) in the work
tuple; the dynamics start from it (``mvg_at_state``), so a pose is never taken back down
through the kinematics. With J = J_t blockdiag(I, E):

    xi = [v; omega] = J_t^-1 l_dot,   X_dot = [v; E^-1 omega]

and J_t^-1 is the one the dynamics need anyway. Allocates nothing, reads no clock.
"""

from __future__ import annotations

import numba
import numpy as np
from numba import njit, types

from shared import numba_cache
from shared.dynamics._assemble import mvg_at_state
from shared.dynamics._kernels import joint_frames_into, twist_jacobian_inverse
from shared.dynamics._tuples import (
    DYN_MODEL_TYPE,
    DYN_NARROW_ROWS,
    DYN_WIDE_ROWS,
    dyn_model_from,
    dyn_work_views,
)
from shared.kinematics import kernels as kk
from shared.kinematics._tuples import FkSettings, split_work
from shared.records import DYNAMICS

numba_cache.install()  # before the first @njit (see shared.numba_cache)

# The cycle's work buffer: a DynWork's, with one more narrow row for the FK's diagnostics
# (3,) and one more wide row for its pose (6,).
CYCLE_NARROW_ROWS = DYN_NARROW_ROWS + 1
CYCLE_WORK_SIZE = 3 * CYCLE_NARROW_ROWS + 6 * (DYN_WIDE_ROWS + 1)
RECORD_TYPE = numba.typeof(np.zeros((), DYNAMICS))


@njit(cache=True)
def _not_valid(rec, last):
    """The "not valid" record: the warm start as pose, zeros elsewhere, no NaN."""
    for k in range(6):
        rec.pose_m_rad[k] = last[k]
        rec.pose_rate[k] = 0.0
        rec.v_n[k] = 0.0
        rec.g_n[k] = 0.0
        for j in range(6):
            rec.m_kg[k, j] = 0.0
    rec.valid = 0


@njit(cache=True, inline="always")
def cycle_into(l_m, l_dot, tick, model, fk, wk, pose, diag, last, rec):
    """One PC cycle into the record ``rec``; returns the status (kinematics' codes).

    l_m (6,) measured leg lengths (m), l_dot (6,) their rates (m/s), ``last`` (6,) the warm
    start, updated on success. Failure (FK status other than CONVERGED, a non-finite or
    short l_dot, a singular J_t or E) writes the "not valid" record and keeps the warm start.
    """
    rec.tick = tick
    rec.fk_iterations = 0
    rec.fk_residual_m = np.inf
    status = kk.INVALID_INPUT
    ok_rate = l_dot.shape[0] == 6
    for i in range(6 if ok_rate else 0):
        ok_rate = ok_rate and np.isfinite(l_dot[i])
    if ok_rate:
        status = kk.forward_warm_into(l_m, last, model.geometry, fk, wk.kin, pose, diag)
        rec.fk_iterations = np.int32(diag[0])
        if np.isfinite(diag[1]):
            rec.fk_residual_m = diag[1]
    if status == kk.CONVERGED:
        kin = wk.kin
        joint_frames_into(kin.n, model.frames, wk.a2, wk.w, wk.tan2)
        cb = np.cos(pose[4])
        if twist_jacobian_inverse(kin.r, kin.n, wk.jt, wk.jinv, wk.scratch) and abs(cb) > 1e-9:
            xi, jinv = wk.xi, wk.jinv
            for k in range(6):
                acc = 0.0
                for i in range(6):
                    acc += jinv[k, i] * l_dot[i]
                xi[k] = acc
            # theta_dot = E^-1 omega (E of shared.kinematics.kernels.euler_rate_into)
            sb, cg, sg = np.sin(pose[4]), np.cos(pose[5]), np.sin(pose[5])
            alpha_d = (cg * xi[3] + sg * xi[4]) / cb
            for k in range(3):
                rec.pose_rate[k] = xi[k]
            rec.pose_rate[3] = alpha_d
            rec.pose_rate[4] = cg * xi[4] - sg * xi[3]
            rec.pose_rate[5] = xi[5] + sb * alpha_d
            mvg_at_state(model, wk, rec.m_kg, rec.v_n, rec.g_n)
            for k in range(6):
                rec.pose_m_rad[k] = pose[k]
            rec.valid = 1
            rec.fk_status = np.int32(status)
            return status
        status = kk.SINGULAR
    rec.fk_status = np.int32(status)
    _not_valid(rec, last)
    return status


@numba_cache.entry(types.int64(kk.IN_VEC, kk.IN_VEC, types.int64, DYN_MODEL_TYPE,
                               kk.FK_SETTINGS_TYPE, kk.VEC, kk.VEC, RECORD_TYPE))
def call_cycle(l_m, l_dot, tick, model, fk, work, last, out):
    """cycle_into for Python callers: ``model`` from dyn_model_args, ``fk`` a plain
    FkSettings tuple, ``work`` (CYCLE_WORK_SIZE,), ``out`` a 0-d DYNAMICS array."""
    rec = out[()]
    if work.shape[0] != CYCLE_WORK_SIZE or last.shape[0] != 6:
        rec.fk_status = np.int32(kk.INVALID_INPUT)
        rec.valid = 0
        return kk.INVALID_INPUT
    narrow, wide = split_work(work, CYCLE_NARROW_ROWS)
    return cycle_into(l_m, l_dot, tick, dyn_model_from(model), FkSettings(*fk),
                      dyn_work_views(narrow, wide), wide[DYN_WIDE_ROWS],
                      narrow[DYN_NARROW_ROWS], last, rec)
