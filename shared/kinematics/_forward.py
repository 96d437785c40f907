"""Forward kinematics by Newton-Raphson (eqs. 1-2), warm-started from the last solution."""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from shared.config import Geometry, KinematicsSettings
from shared.kinematics import kernels as k


class FkStatus(enum.IntEnum):
    """Outcome of one forward-kinematics solve."""

    CONVERGED = k.CONVERGED  # every leg residual below the tolerance
    ITERATION_LIMIT = k.ITERATION_LIMIT  # fk_max_iterations steps without converging
    DIVERGED = k.DIVERGED  # a residual above fk_divergence_limit_m, or not finite
    SINGULAR = k.SINGULAR  # Jacobian 1-norm condition above fk_condition_limit
    INVALID_INPUT = k.INVALID_INPUT  # NaN, or a length outside the stroke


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


class ForwardKinematics:
    """Warm-started Newton-Raphson solver; holds the last converged pose, nothing else.

    ``solve`` never raises on its inputs: bad ones give a status. A failed solve leaves the
    warm start where it was, so one bad sample does not poison the next.
    """

    def __init__(self, geometry: Geometry, settings: KinematicsSettings,
                 start_pose: np.ndarray | None = None):
        self.base = np.ascontiguousarray(geometry.base_joints_m, dtype=float)
        self.plat = np.ascontiguousarray(geometry.platform_joints_m, dtype=float)
        self.z0 = float(geometry.neutral_height_m)
        self.lmin = float(geometry.leg_length_min_m)
        self.lmax = float(geometry.leg_length_max_m)
        self.tol = float(settings.fk_tolerance_m)
        self.max_iter = int(settings.fk_max_iterations)
        self.div_limit = float(settings.fk_divergence_limit_m)
        self.cond_limit = float(settings.fk_condition_limit)
        self._last = np.zeros(6)
        self._pose = np.empty(6)
        self._diag = np.empty(3)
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

    def solve(self, lengths_m: np.ndarray) -> FkResult:
        """Pose from six measured leg lengths (m), starting from the last converged pose."""
        return self.solve_from(lengths_m, self._last)

    def solve_from(self, lengths_m: np.ndarray, guess: np.ndarray) -> FkResult:
        """Pose from six leg lengths starting at ``guess``; updates the warm start on success."""
        # The kernel does no bounds checks: exactly six lengths and a (6,) start, no broadcast.
        try:
            lengths = np.ascontiguousarray(lengths_m, dtype=float)
            start = np.ascontiguousarray(guess, dtype=float)
        except (ValueError, TypeError):
            lengths = start = np.empty(0)
        if lengths.shape != (6,) or start.shape != (6,):
            pose = start.copy() if start.shape == (6,) else np.full(6, np.nan)
            return FkResult(pose, 0, float("nan"), FkStatus.INVALID_INPUT)
        status = k.forward_into(lengths, start, self.base,
                                self.plat, self.z0, self.lmin, self.lmax, self.tol,
                                self.max_iter, self.div_limit, self.cond_limit, self._pose,
                                self._diag)
        if status == k.CONVERGED:
            self._last[:] = self._pose
        return FkResult(self._pose.copy(), int(self._diag[0]), float(self._diag[1]),
                        FkStatus(status))
