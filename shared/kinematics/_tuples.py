"""The model and work tuples the compiled kinematics kernels take (MjModel / MjData style).

A kernel reads the machine from a *model* tuple (immutable: geometry, limits, solver
settings, built once per machine) and does its arithmetic in a *work* tuple of preallocated
arrays (owned by one caller, reused on every call), so it allocates nothing and its
arguments cannot be swapped silently: inside compiled code fields are read by name.

Across the Python -> numba boundary the same things travel in the cheapest form numba's
dispatcher types (measured: each array inside a tuple costs it about 0.1 us, a NamedTuple
about 0.5 us more than a plain tuple): a model as the plain tuple of its fields
(``tuple(model)``), a work tuple as ONE flat float64 buffer whose views are laid out by the
shapes below (``*_SHAPES``, in field order, the one place they are stated). The compiled
entry points rebuild the named tuples from these at no cost. The builders below are the
only way the tuples are made: their array flags (C-contiguous float64, the model's
read-only) are part of the entry points' numba signatures (``*_TYPE``).
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np
from numba import njit

from shared import numba_cache

numba_cache.install()  # before the first @njit: caches stamped with every kernel source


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


def buffer_layout(shapes, narrow0: int = 0, wide0: int = 0):
    """Where fields of ``shapes`` sit in a work buffer: (parts, starts, narrow rows, wide rows).

    A work buffer is one flat float64 array read as two stacks of rows: a *narrow* part
    (rows of 3) followed by a *wide* part (rows of 6). A (k, 3) field is k narrow rows, a
    (k, 6) field k wide rows, a (3,) or (6,) field one row; every view is then a block of
    whole rows, C-contiguous, and made by slicing alone (a reshape calls numba's C helper,
    about 30 ns each, measured). ``parts[i]`` is 0 (narrow) or 1 (wide), ``starts[i]`` the
    field's first row in its part, counted on from ``narrow0`` / ``wide0``.
    """
    parts, starts, at = [], [], [narrow0, wide0]
    for shape in shapes:
        width = shape[-1]
        if len(shape) not in (1, 2) or width not in (3, 6):
            raise ValueError(f"work field shape {shape}: expected (k, 3), (k, 6), (3,) or (6,)")
        part = 0 if width == 3 else 1
        parts.append(part)
        starts.append(at[part])
        at[part] += shape[0] if len(shape) == 2 else 1
    return tuple(parts), tuple(starts), at[0], at[1]


def split_buffer(buf: np.ndarray, narrow_rows: int) -> tuple[np.ndarray, np.ndarray]:
    """The (narrow_rows, 3) and (rest, 6) parts of a flat work buffer (numpy views)."""
    return buf[:3 * narrow_rows].reshape(narrow_rows, 3), buf[3 * narrow_rows:].reshape(-1, 6)


def buffer_views(shapes, narrow: np.ndarray, wide: np.ndarray, narrow0: int = 0,
                 wide0: int = 0) -> list[np.ndarray]:
    """numpy views of fields of ``shapes`` (laid out by buffer_layout) in the two parts."""
    parts, starts, _, _ = buffer_layout(shapes, narrow0, wide0)
    views = []
    for part, start, shape in zip(parts, starts, shapes, strict=True):
        rows = (narrow, wide)[part]
        views.append(rows[start:start + shape[0]] if len(shape) == 2 else rows[start])
    return views


_KP, _KS, KIN_NARROW_ROWS, KIN_WIDE_ROWS = buffer_layout(KIN_WORK_SHAPES)
KIN_WORK_SIZE = 3 * KIN_NARROW_ROWS + 6 * KIN_WIDE_ROWS


@njit(cache=True, inline="always")
def split_work(buf, narrow_rows):
    """The narrow (rows, 3) and wide (rows, 6) parts of a flat work buffer (two reshapes)."""
    n = 3 * narrow_rows
    return buf[:n].reshape((narrow_rows, 3)), buf[n:].reshape((-1, 6))


@njit(cache=True, inline="always")
def kin_work_views(narrow, wide):
    """KinWork of views into the two parts of a work buffer, in field order (_KP, _KS)."""
    return KinWork(narrow[_KS[0]:_KS[0] + 3], narrow[_KS[1]:_KS[1] + 6],
                   narrow[_KS[2]:_KS[2] + 6], wide[_KS[3]], narrow[_KS[4]:_KS[4] + 3],
                   narrow[_KS[5]:_KS[5] + 3], wide[_KS[6]:_KS[6] + 6], wide[_KS[7]:_KS[7] + 6],
                   wide[_KS[8]:_KS[8] + 6], wide[_KS[9]:_KS[9] + 6])


@njit(cache=True, inline="always")
def kin_work_from(buf):
    """KinWork of a flat kinematics work buffer (KIN_WORK_SIZE,)."""
    narrow, wide = split_work(buf, KIN_NARROW_ROWS)
    return kin_work_views(narrow, wide)


def frozen(a, shape: tuple[int, ...], item: str) -> np.ndarray:
    """A read-only C-contiguous float64 copy of ``a``; ValueError naming ``item`` if its shape
    is not ``shape`` (what the kernels' model tuples hold)."""
    out = np.array(a, dtype=np.float64, order="C", copy=True)
    if out.shape != shape:
        raise ValueError(f"{item}: found shape {out.shape}, expected {shape}")
    out.setflags(write=False)
    return out


def leg_geometry(base_m, platform_m, z0_m: float, length_min_m: float,
                 length_max_m: float) -> LegGeometry:
    """A LegGeometry of read-only copies; ValueError naming the item if a shape is wrong."""
    return LegGeometry(frozen(base_m, (6, 3), "leg geometry base_m"),
                       frozen(platform_m, (6, 3), "leg geometry platform_m"),
                       float(z0_m), float(length_min_m), float(length_max_m))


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
    """A fresh flat work buffer (KIN_WORK_SIZE zeros) for the kinematics entry points."""
    return np.zeros(KIN_WORK_SIZE)


def kin_work_of(buf: np.ndarray, narrow_rows: int = KIN_NARROW_ROWS) -> KinWork:
    """The KinWork views (numpy) of a work buffer whose narrow part has ``narrow_rows`` rows,
    as the compiled split_work + kin_work_views make them."""
    return KinWork(*buffer_views(KIN_WORK_SHAPES, *split_buffer(buf, narrow_rows)))


# numba types of what crosses into the entry points, as the builders make it.
LEG_GEOMETRY_TYPE = numba.typeof(tuple(leg_geometry(np.zeros((6, 3)), np.zeros((6, 3)),
                                                    0.0, 0.0, 0.0)))
FK_SETTINGS_TYPE = numba.typeof(tuple(FkSettings(0.0, 0, 0.0, 0.0)))
