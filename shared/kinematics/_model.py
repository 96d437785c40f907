"""The platform's kinematics as a model object over its geometry (no state, no clock)."""

from __future__ import annotations

import numpy as np

from shared import geometry
from shared.config import Geometry
from shared.kinematics import kernels as k
from shared.kinematics._tuples import kin_work_buffer, kin_work_of, leg_geometry_of


def _poses(x: np.ndarray) -> tuple[np.ndarray, bool]:
    """(N,6) contiguous float64 view of a (6,) or (N,6) input, and whether it was one pose."""
    a = np.ascontiguousarray(x, dtype=float)
    if a.shape == (6,):
        return a[None, :], True
    if a.ndim != 2 or a.shape[1] != 6:
        raise ValueError(f"pose array: found shape {a.shape}, expected (6,) or (N, 6)")
    return a, False


def _one_pose(x: np.ndarray, what: str = "pose") -> np.ndarray:
    """A contiguous float64 (6,) copy-or-view of ``x``; ValueError naming ``what`` otherwise.

    The compiled kernels do no bounds checks: a short array would be read past its end.
    """
    a = np.ascontiguousarray(x, dtype=float)
    if a.shape != (6,):
        raise ValueError(f"{what}: found shape {a.shape}, expected (6,)")
    return a


class Kinematics:
    """Inverse kinematics, Jacobians and velocity forward kinematics of one geometry.

    Poses are X = [x, y, z, alpha, beta, gamma] (m, rad) of O_u relative to neutral; leg
    lengths are joint centre to joint centre (m). Methods accept one pose (6,) or N poses
    (N, 6) and answer in the same form. ``model`` is the kernels' LegGeometry tuple; the
    work tuple is the instance's own, so one instance must not serve two threads at once.
    """

    def __init__(self, geometry: Geometry):
        self.geometry = geometry
        self.model = leg_geometry_of(geometry)
        self._args = tuple(self.model)  # what the compiled entry points take
        self._buffer = kin_work_buffer()
        self._work = kin_work_of(self._buffer)

    def leg_lengths(self, pose: np.ndarray) -> np.ndarray:
        """Closed-form inverse kinematics: lengths (6,) or (N, 6), m."""
        poses, single = _poses(pose)
        out = np.empty((poses.shape[0], 6))
        k.call_lengths_batch(poses, self._args, self._buffer, out)
        return out[0] if single else out

    def leg_motion(self, pose, rate, acc) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(l, l_dot, l_ddot), each (6,) or (N, 6), from pose, pose rate and acceleration."""
        poses, single = _poses(pose)
        rates, _ = _poses(rate)
        accs, _ = _poses(acc)
        if not poses.shape == rates.shape == accs.shape:
            raise ValueError(f"leg_motion: shapes {poses.shape}, {rates.shape}, {accs.shape} "
                             "differ, expected the same (N, 6)")
        l, ld, ldd = (np.empty_like(poses) for _ in range(3))
        k.call_leg_motion_batch(poses, rates, accs, self._args, self._buffer, l, ld, ldd)
        return (l[0], ld[0], ldd[0]) if single else (l, ld, ldd)

    def legs(self, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Leg geometry of one pose: R (3,3), r_i = R a_i (6,3), unit n_i (6,3), l (6,)."""
        p = _one_pose(pose)
        rot, r, n, l = np.empty((3, 3)), np.empty((6, 3)), np.empty((6, 3)), np.empty(6)
        k.call_legs(p, self._args, rot, r, n, l)
        return rot, r, n, l

    def jacobian(self, pose: np.ndarray) -> np.ndarray:
        """J (6,6) with l_dot = J X_dot for pose rates [x_d, y_d, z_d, alpha_d, beta_d, gamma_d]."""
        jac, _ = self.jacobian_and_dot(pose, np.zeros(6))
        return jac

    def jacobian_dot(self, pose: np.ndarray, rate: np.ndarray) -> np.ndarray:
        """dJ/dt (6,6) along pose rate ``rate``: l_ddot = J X_ddot + J_dot X_dot."""
        return self.jacobian_and_dot(pose, rate)[1]

    def jacobian_and_dot(self, pose, rate) -> tuple[np.ndarray, np.ndarray]:
        """(J, J_dot), each (6,6), at one pose and pose rate."""
        p = _one_pose(pose)
        v = _one_pose(rate, "pose rate")
        lengths = np.empty((3, 6))
        k.call_leg_motion(p, v, np.zeros(6), self._args, self._buffer, lengths[0], lengths[1],
                          lengths[2])
        return self._work.jac.copy(), self._work.jdot.copy()

    def twist_jacobian(self, pose: np.ndarray) -> np.ndarray:
        """J_t (6,6) with l_dot = J_t [v; omega], v of O_u and omega in the base frame."""
        _, r, n, _ = self.legs(pose)
        return geometry.twist_jacobian(r, n)

    def pose_rate(self, pose: np.ndarray, leg_rates: np.ndarray) -> np.ndarray:
        """Velocity forward kinematics X_dot = J^-1 l_dot (6,), at one pose.

        Raises numpy.linalg.LinAlgError at an exactly singular pose; use outside the 1 ms path.
        """
        return np.linalg.solve(self.jacobian(pose), np.asarray(leg_rates, dtype=float))

    def condition(self, pose: np.ndarray) -> float:
        """1-norm condition number of J at one pose (``shared.geometry.condition_number``): the
        measure of the FK's singularity limit (``kinematics.fk_condition_limit``) and of
        ``spm check``."""
        return float(geometry.condition_number(self.jacobian(pose)))
