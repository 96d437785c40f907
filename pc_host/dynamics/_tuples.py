"""The model and work tuples of the compiled dynamics (MjModel / MjData style).

``DynModel`` is the machine, fixed at construction: the legs' geometry (the kinematics'
``LegGeometry``), the universal joints' frames and the packed inertias (``_params``).
``DynWork`` is one caller's preallocated arrays; it holds a kinematics ``KinWork``, so the
leg state (R, r_i, n_i, l_i, E) that the forward kinematics leaves there at the solution is
the state the dynamics read, never computed twice. The builders are the only way these are
made: their array flags are part of the kernels' eager numba signatures (``*_TYPE``).
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

from pc_host.dynamics._params import N_PARAMS, pack_parameters
from shared import kinematics as kt


class DynModel(NamedTuple):
    """The machine for the dynamics kernels (read-only arrays)."""

    geometry: kt.LegGeometry
    frames: np.ndarray  # (6, 3, 3) rows e1, e2, e3 of each universal joint, base frame
    prm: np.ndarray  # (N_PARAMS,) inertias, damping, gravity; indices in _params


class DynWork(NamedTuple):
    """Scratch of the dynamics kernels at one state (C-contiguous float64)."""

    kin: kt.KinWork  # rot, r, n, l, e, edot of the legs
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


def _frozen(a, shape) -> np.ndarray:
    out = np.array(a, dtype=np.float64, order="C", copy=True)
    if out.shape != shape:
        raise ValueError(f"dynamics model: found shape {out.shape}, expected {shape}")
    out.setflags(write=False)
    return out


def dyn_model(geometry: kt.LegGeometry, frames, prm) -> DynModel:
    """A DynModel of read-only copies of ``frames`` (6,3,3) and ``prm`` (N_PARAMS,)."""
    return DynModel(geometry, _frozen(frames, (6, 3, 3)), _frozen(prm, (N_PARAMS,)))


def dyn_model_of(machine) -> DynModel:
    """The DynModel of a ``shared.config.Machine``."""
    return dyn_model(kt.leg_geometry_of(machine.geometry),
                     kt.universal_joint_frames(machine.geometry), pack_parameters(machine))


def dyn_work() -> DynWork:
    """A fresh work tuple (zeros)."""
    m6 = [np.zeros((6, 6)) for _ in range(5)]
    return DynWork(kt.kin_work(), np.zeros((6, 3)), np.zeros((6, 3)), np.zeros(6), m6[0],
                   m6[1], m6[2], m6[3], np.zeros(6), np.zeros(6), np.zeros(6), np.zeros(6),
                   np.zeros(6), np.zeros(6), m6[4])


DYN_MODEL_TYPE = numba.typeof(dyn_model(kt.leg_geometry(np.zeros((6, 3)), np.zeros((6, 3)),
                                                        0.0, 0.0, 0.0),
                                        np.zeros((6, 3, 3)), np.zeros(N_PARAMS)))
DYN_WORK_TYPE = numba.typeof(dyn_work())
