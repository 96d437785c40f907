"""The model and work tuples of the compiled dynamics (MjModel / MjData style).

``DynModel`` is the machine, fixed at construction: the legs' geometry (the kinematics'
``LegGeometry``), the universal joints' frames and the packed inertias (``_params``).
``DynWork`` is one caller's preallocated arrays; it holds a kinematics ``KinWork``, so the
leg state (R, r_i, n_i, l_i, E) that the forward kinematics leaves there at the solution is
the state the dynamics read, never computed twice. As in ``shared.kinematics._tuples``, a
model crosses from Python as a plain tuple (``dyn_model_args``) and a work tuple as one
(rows, 6) buffer laid out by ``DYN_WORK_SHAPES``; the compiled entry points rebuild the
named tuples.
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np
from numba import njit

from shared import kinematics as kt
from shared import numba_cache
from shared.dynamics._params import N_PARAMS, pack_parameters
from shared.kinematics._tuples import (
    KIN_NARROW_ROWS,
    KIN_WIDE_ROWS,
    frozen,
    kin_work_views,
    split_buffer,
    split_work,
)

numba_cache.install()  # before the first @njit (see shared.numba_cache)


class DynModel(NamedTuple):
    """The machine for the dynamics kernels (read-only arrays)."""

    geometry: kt.LegGeometry
    frames: np.ndarray  # (6, 3, 3) rows e1, e2, e3 of each universal joint, base frame
    prm: np.ndarray  # (N_PARAMS,) inertias, damping, gravity; indices in _params


class DynWork(NamedTuple):
    """Scratch of the dynamics kernels at one state (views of one buffer)."""

    kin: kt.KinWork  # rot, r, n, l, e, edot of the legs (the first rows of each part)
    a2: np.ndarray  # (6, 3) second hinge axis of each universal joint
    w: np.ndarray  # (6, 3) e1 x a2, n . w = cos(theta2)
    tan2: np.ndarray  # (6,) tan(theta2)
    jt: np.ndarray  # (6, 6) twist Jacobian J_t, l_dot = J_t xi
    jinv: np.ndarray  # (6, 6) J_t^-1
    scratch: np.ndarray  # (6, 6)
    mt: np.ndarray  # (6, 6) twist-space inertia M_t
    xi: np.ndarray  # (6,) platform twist [v; omega], m/s, rad/s
    xid: np.ndarray  # (6,) its derivative
    wr: np.ndarray  # (6,) wrench W
    ld: np.ndarray  # (6,) l_dot of the motion, m/s
    ldd: np.ndarray  # (6,) l_ddot of the motion, m/s^2
    zero: np.ndarray  # (6,) zeros
    tmp: np.ndarray  # (6, 6)


# The fields after ``kin``, in order.
DYN_WORK_SHAPES = ((6, 3), (6, 3), (6,), (6, 6), (6, 6), (6, 6), (6, 6), (6,), (6,), (6,),
                   (6,), (6,), (6,), (6, 6))
_DP, _DS, DYN_NARROW_ROWS, DYN_WIDE_ROWS = kt.buffer_layout(DYN_WORK_SHAPES, KIN_NARROW_ROWS,
                                                            KIN_WIDE_ROWS)
DYN_WORK_SIZE = 3 * DYN_NARROW_ROWS + 6 * DYN_WIDE_ROWS


@njit(cache=True, inline="always")
def dyn_work_views(narrow, wide):
    """DynWork of views into the two parts of a work buffer, in field order (_DP, _DS)."""
    return DynWork(kin_work_views(narrow, wide),
                   narrow[_DS[0]:_DS[0] + 6], narrow[_DS[1]:_DS[1] + 6], wide[_DS[2]],
                   wide[_DS[3]:_DS[3] + 6], wide[_DS[4]:_DS[4] + 6], wide[_DS[5]:_DS[5] + 6],
                   wide[_DS[6]:_DS[6] + 6], wide[_DS[7]], wide[_DS[8]], wide[_DS[9]],
                   wide[_DS[10]], wide[_DS[11]], wide[_DS[12]], wide[_DS[13]:_DS[13] + 6])


@njit(cache=True, inline="always")
def dyn_work_from(buf, narrow_rows):
    """DynWork of a flat work buffer whose narrow part has ``narrow_rows`` rows
    (DYN_NARROW_ROWS, or more where a caller appends rows of its own)."""
    narrow, wide = split_work(buf, narrow_rows)
    return dyn_work_views(narrow, wide)


@njit(cache=True, inline="always")
def dyn_model_from(args):
    """The DynModel of its plain-tuple form ``(tuple(geometry), frames, prm)``."""
    return DynModel(kt.LegGeometry(*args[0]), args[1], args[2])


def dyn_model(geometry: kt.LegGeometry, frames, prm) -> DynModel:
    """A DynModel of read-only copies of ``frames`` (6,3,3) and ``prm`` (N_PARAMS,)."""
    return DynModel(geometry, frozen(frames, (6, 3, 3), "dynamics model frames"),
                    frozen(prm, (N_PARAMS,), "dynamics model prm"))


def dyn_model_of(machine) -> DynModel:
    """The DynModel of a ``shared.config.Machine``."""
    return dyn_model(kt.leg_geometry_of(machine.geometry),
                     kt.universal_joint_frames(machine.geometry), pack_parameters(machine))


def dyn_model_args(model: DynModel) -> tuple:
    """The plain-tuple form the compiled entry points take."""
    return (tuple(model.geometry), model.frames, model.prm)


def dyn_work_buffer() -> np.ndarray:
    """A fresh flat work buffer (DYN_WORK_SIZE zeros)."""
    return np.zeros(DYN_WORK_SIZE)


def dyn_work_of(buf: np.ndarray, narrow_rows: int = DYN_NARROW_ROWS) -> DynWork:
    """The DynWork views (numpy) of a work buffer, as the compiled dyn_work_from makes them."""
    narrow, wide = split_buffer(buf, narrow_rows)
    return DynWork(kt.KinWork(*kt.buffer_views(kt.KIN_WORK_SHAPES, narrow, wide)),
                   *kt.buffer_views(DYN_WORK_SHAPES, narrow, wide, KIN_NARROW_ROWS,
                                    KIN_WIDE_ROWS))


DYN_MODEL_TYPE = numba.typeof(dyn_model_args(dyn_model(
    kt.leg_geometry(np.zeros((6, 3)), np.zeros((6, 3)), 0.0, 0.0, 0.0), np.zeros((6, 3, 3)),
    np.zeros(N_PARAMS))))
