"""Forward kinematics by Newton-Raphson (eqs. 1-2), warm-started from the last solution."""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from shared.config import Geometry, KinematicsSettings
from shared.kinematics import kernels as k
from shared.kinematics._tuples import fk_settings_of, kin_work_buffer, leg_geometry_of


class FkStatus(enum.IntEnum):
    """Outcome of one forward-kinematics solve."""

    CONVERGED = k.CONVERGED  # every leg residual below the tolerance
    ITERATION_LIMIT = k.ITERATION_LIMIT  # fk_max_iterations steps without converging
    DIVERGED = k.DIVERGED  # a residual above fk_divergence_limit_m, or not finite
    SINGULAR = k.SINGULAR  # Jacobian 1-norm condition above fk_condition_limit
    INVALID_INPUT = k.INVALID_INPUT  # NaN, a length outside the stroke, not six numbers


@dataclass(frozen=True)
class FkResult:
    """One solve: pose (6,) in m and rad, Newton steps taken, max |l(X) - l_a| in m, status.

    On a failure ``pose`` is the last iterate (the start pose for INVALID_INPUT) and must not
    be used as a measurement.
    """

    pose: np.ndarray
    iterations: int
    residual_m: float
    status: FkStatus

    @property
    def ok(self) -> bool:
        return self.status is FkStatus.CONVERGED


def _as_vector(x) -> np.ndarray | None:
    """C-contiguous float64 (6,) of ``x``, or None if it is not six numbers."""
    try:
        a = np.ascontiguousarray(x, dtype=float)
    except (ValueError, TypeError):
        return None
    return a if a.shape == (6,) else None


class ForwardKinematics:
    """Warm-started Newton-Raphson solver; holds the last converged pose, nothing else.

    ``solve_into`` is the hot path: it returns the status (an int, ``FkStatus`` values) and
    leaves the pose in ``pose`` (6,) and ``[iterations, residual_m, condition]`` in
    ``diagnostics`` (3,), arrays the solver owns and overwrites on every solve (copy what you
    keep). ``solve`` / ``solve_from`` wrap the same kernel in an ``FkResult``. None of them
    raises on its inputs: bad ones give INVALID_INPUT. A failed solve leaves the warm start
    where it was, so one bad sample does not poison the next. ``model``, ``settings`` are
    the kernels' tuples (``shared.kinematics.kernels.forward_into``).
    """

    def __init__(self, geometry: Geometry, settings: KinematicsSettings,
                 start_pose: np.ndarray | None = None):
        self.model = leg_geometry_of(geometry)
        self.settings = fk_settings_of(settings)
        self._geo, self._fk = tuple(self.model), tuple(self.settings)  # as the kernels take them
        self._buffer = kin_work_buffer()
        self._last = np.zeros(6)
        self.pose = np.zeros(6)
        self.diagnostics = np.zeros(3)
        self.reset(start_pose)

    @property
    def last_pose(self) -> np.ndarray:
        """The warm start: the last converged pose (a copy), m and rad."""
        return self._last.copy()

    def reset(self, pose: np.ndarray | None = None) -> None:
        """Set the warm start to ``pose`` (default: neutral, all zeros); ValueError if it is
        not six finite numbers."""
        if pose is None:
            self._last[:] = 0.0
            return
        p = np.asarray(pose, dtype=float)
        if p.shape != (6,) or not np.all(np.isfinite(p)):
            raise ValueError(f"warm-start pose: found {p!r}, expected six finite numbers")
        self._last[:] = p

    def solve_into(self, lengths_m: np.ndarray) -> int:
        """Solve from six measured leg lengths (m) starting at the warm start; the status.

        Allocation-free for a C-contiguous float64 (6,) input; anything else is converted
        (slow path) or, if it is not six numbers, INVALID_INPUT.
        """
        try:
            return k.call_forward_warm(lengths_m, self._last, self._geo, self._fk, self._buffer,
                                       self.pose, self.diagnostics)
        except TypeError:  # wrong dtype or layout: the compiled signature refused it
            lengths = _as_vector(lengths_m)
            if lengths is None:
                self.pose[:] = self._last
                self.diagnostics[:] = (0.0, np.nan, np.nan)
                return k.INVALID_INPUT
            return k.call_forward_warm(lengths, self._last, self._geo, self._fk, self._buffer,
                                       self.pose, self.diagnostics)

    def solve(self, lengths_m: np.ndarray) -> FkResult:
        """Pose from six measured leg lengths (m), starting from the last converged pose."""
        return self._result(self.solve_into(lengths_m))

    def solve_from(self, lengths_m: np.ndarray, guess: np.ndarray) -> FkResult:
        """Pose from six leg lengths starting at ``guess``; updates the warm start on success."""
        lengths, start = _as_vector(lengths_m), _as_vector(guess)
        if lengths is None or start is None:
            pose = start.copy() if start is not None else np.full(6, np.nan)
            return FkResult(pose, 0, float("nan"), FkStatus.INVALID_INPUT)
        status = k.call_forward(lengths, start, self._geo, self._fk, self._buffer, self.pose,
                                self.diagnostics)
        if status == k.CONVERGED:
            self._last[:] = self.pose
        return self._result(status)

    def _result(self, status: int) -> FkResult:
        return FkResult(self.pose.copy(), int(self.diagnostics[0]), float(self.diagnostics[1]),
                        FkStatus(status))
