"""The model and work tuples the compiled kinematics kernels take (MjModel / MjData style).

A kernel reads the machine from a *model* tuple (immutable: geometry, limits, solver
settings, built once per machine) and does its arithmetic in a *work* tuple of preallocated
arrays (owned by one caller, reused on every call), so it allocates nothing and its
arguments cannot be swapped silently: fields are read by name, and a model passed where a
work tuple belongs is a TypeError of the eagerly declared signatures.

The builders below are the only way these tuples are made: their array flags (C-contiguous
float64, the model's read-only) are part of the kernels' numba signatures (``*_TYPE``).
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np


class LegGeometry(NamedTuple):
    """Joint coordinates and strokes of the six legs (SI)."""

    base_m: np.ndarray  # (6, 3) base joint centres b_i, base frame, read-only
    platform_m: np.ndarray  # (6, 3) platform joint centres a_i, platform frame, read-only
    z0_m: float  # height of O_u above the base frame at neutral
    length_min_m: float  # shortest leg, joint centre to joint centre
    length_max_m: float  # longest leg


class FkSettings(NamedTuple):
    """Stopping constants of the Newton-Raphson forward kinematics (``[kinematics]``)."""

    tolerance_m: float  # converged when every |l(X) - l_a| is below
    max_iterations: int  # Newton steps before ITERATION_LIMIT
    divergence_limit_m: float  # a step leaving a residual above this: DIVERGED
    condition_limit: float  # 1-norm condition of J above this: SINGULAR


class KinWork(NamedTuple):
    """Scratch and results of the kinematics kernels at one pose (all C-contiguous float64).

    After ``forward_into`` converges, ``rot``, ``r``, ``n`` and ``l`` hold the legs at the
    solution: the kinematic state that the PC cycle hands on to the dynamics.
    """

    rot: np.ndarray  # (3, 3) R = Rz Ry Rx
    r: np.ndarray  # (6, 3) r_i = R a_i, m
    n: np.ndarray  # (6, 3) unit leg directions n_i
    l: np.ndarray  # (6,) leg lengths, m
    e: np.ndarray  # (3, 3) Euler-rate map E, omega = E theta_dot
    edot: np.ndarray  # (3, 3) dE/dt
    jac: np.ndarray  # (6, 6) J, l_dot = J X_dot
    jdot: np.ndarray  # (6, 6) dJ/dt
    inv: np.ndarray  # (6, 6) J^-1 (inside forward_into)
    scratch: np.ndarray  # (6, 6) scratch of the inversion


def _frozen(a) -> np.ndarray:
    out = np.array(a, dtype=np.float64, order="C", copy=True)
    out.setflags(write=False)
    return out


def leg_geometry(base_m, platform_m, z0_m: float, length_min_m: float,
                 length_max_m: float) -> LegGeometry:
    """A LegGeometry of read-only copies; ValueError naming the item if a shape is wrong."""
    base, plat = _frozen(base_m), _frozen(platform_m)
    for name, a in (("base_m", base), ("platform_m", plat)):
        if a.shape != (6, 3):
            raise ValueError(f"leg geometry {name}: found shape {a.shape}, expected (6, 3)")
    return LegGeometry(base, plat, float(z0_m), float(length_min_m), float(length_max_m))


def leg_geometry_of(geometry) -> LegGeometry:
    """The LegGeometry of a ``shared.config.Geometry``."""
    return leg_geometry(geometry.base_joints_m, geometry.platform_joints_m,
                        geometry.neutral_height_m, geometry.leg_length_min_m,
                        geometry.leg_length_max_m)


def fk_settings_of(settings) -> FkSettings:
    """The FkSettings of a ``shared.config.KinematicsSettings``."""
    return FkSettings(float(settings.fk_tolerance_m), int(settings.fk_max_iterations),
                      float(settings.fk_divergence_limit_m), float(settings.fk_condition_limit))


def kin_work() -> KinWork:
    """A fresh work tuple (zeros)."""
    return KinWork(np.zeros((3, 3)), np.zeros((6, 3)), np.zeros((6, 3)), np.zeros(6),
                   np.zeros((3, 3)), np.zeros((3, 3)), np.zeros((6, 6)), np.zeros((6, 6)),
                   np.zeros((6, 6)), np.zeros((6, 6)))


# numba types of the tuples as the builders make them, for the kernels' signatures.
LEG_GEOMETRY_TYPE = numba.typeof(leg_geometry(np.zeros((6, 3)), np.zeros((6, 3)), 0.0, 0.0, 0.0))
FK_SETTINGS_TYPE = numba.typeof(FkSettings(0.0, 0, 0.0, 0.0))
KIN_WORK_TYPE = numba.typeof(kin_work())
