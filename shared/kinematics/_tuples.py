"""The model and work tuples the compiled kinematics kernels take (MjModel / MjData style).

A kernel reads the machine from a *model* tuple (immutable: geometry, limits, solver
settings, built once per machine) and does its arithmetic in a *work* tuple of preallocated
arrays (owned by one caller, reused on every call), so it allocates nothing and its
arguments cannot be swapped silently: inside compiled code fields are read by name.

Across the Python -> numba boundary the same things travel in the cheapest form numba's
dispatcher types (measured: each array inside a tuple costs it about 0.1 us, a NamedTuple
about 0.5 us more than a plain tuple): a model as the plain tuple of its fields
(``tuple(model)``), a work tuple as ONE (rows, 6) float64 buffer whose views are laid out by
the shapes below (``*_SHAPES``, in field order, the one place they are stated). The compiled
entry points rebuild the named tuples from these at no cost. The builders below are the
only way the tuples are made: their array flags (C-contiguous float64, the model's
read-only) are part of the entry points' eager numba signatures (``*_TYPE``).
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np
from numba import njit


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
    """Scratch and results of the kinematics kernels at one pose (views of one buffer).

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


KIN_WORK_SHAPES = ((3, 3), (6, 3), (6, 3), (6,), (3, 3), (3, 3), (6, 6), (6, 6), (6, 6), (6, 6))
WORK_COLUMNS = 6  # work buffers are (rows, 6): each field is a block of whole rows


def buffer_layout(shapes) -> tuple[tuple[int, ...], int]:
    """(first row of each field, rows in all) for fields of ``shapes`` stacked in a
    (rows, WORK_COLUMNS) buffer: a (k, c) field takes k rows (its first c columns), a (c,)
    field one row."""
    starts, at = [], 0
    for shape in shapes:
        if len(shape) not in (1, 2) or shape[-1] > WORK_COLUMNS:
            raise ValueError(f"work field shape {shape}: expected (k,) or (k, c), c <= 6")
        starts.append(at)
        at += shape[0] if len(shape) == 2 else 1
    return tuple(starts), at


def buffer_views(cls, shapes, buf: np.ndarray, base: int = 0):
    """``cls`` of numpy views into the (rows, 6) ``buf`` laid out by ``shapes`` from row
    ``base``; what the compiled ``*_views`` functions make."""
    starts, _ = buffer_layout(shapes)
    return cls(*(buf[base + s:base + s + shape[0], :shape[1]] if len(shape) == 2
                 else buf[base + s, :shape[0]]
                 for s, shape in zip(starts, shapes, strict=True)))


_KS, KIN_WORK_ROWS = buffer_layout(KIN_WORK_SHAPES)


@njit(cache=True, inline="always")
def kin_work_views(buf, base):
    """KinWork of views into ``buf`` (rows, 6) from row ``base``, in field order.

    Row blocks, not reshapes: slicing is plain arithmetic, a reshape calls into numba's C
    helper (about 30 ns each, measured). The 6-wide fields are C-contiguous, the 3-wide ones
    strided views (the inner kernels are compiled for either).
    """
    return KinWork(buf[base + _KS[0]:base + _KS[0] + 3, :3],
                   buf[base + _KS[1]:base + _KS[1] + 6, :3],
                   buf[base + _KS[2]:base + _KS[2] + 6, :3],
                   buf[base + _KS[3]],
                   buf[base + _KS[4]:base + _KS[4] + 3, :3],
                   buf[base + _KS[5]:base + _KS[5] + 3, :3],
                   buf[base + _KS[6]:base + _KS[6] + 6],
                   buf[base + _KS[7]:base + _KS[7] + 6],
                   buf[base + _KS[8]:base + _KS[8] + 6],
                   buf[base + _KS[9]:base + _KS[9] + 6])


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


def kin_work_buffer() -> np.ndarray:
    """A fresh work buffer (KIN_WORK_ROWS, 6) of zeros for the kinematics entry points."""
    return np.zeros((KIN_WORK_ROWS, WORK_COLUMNS))


def kin_work_of(buf: np.ndarray, base: int = 0) -> KinWork:
    """The KinWork views (numpy) of a work buffer, as the compiled kin_work_views makes them."""
    return buffer_views(KinWork, KIN_WORK_SHAPES, buf, base)


# numba types of what crosses into the entry points, as the builders make it.
LEG_GEOMETRY_TYPE = numba.typeof(tuple(leg_geometry(np.zeros((6, 3)), np.zeros((6, 3)),
                                                    0.0, 0.0, 0.0)))
FK_SETTINGS_TYPE = numba.typeof(tuple(FkSettings(0.0, 0, 0.0, 0.0)))
