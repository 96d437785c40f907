"""Point-to-point motion: the quintic minimum-jerk profile between two poses."""

from __future__ import annotations

import math

import numpy as np

from ._bounds import check_move
from ._sample import TrajectoryError, TrajectorySample, as_times, check_duration

# Extremes of the normalised profile s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 on [0, 1]:
# s' peaks at tau = 1/2 with 30/16, |s''| at tau = (3 -+ sqrt 3)/6 with 10/sqrt 3.
PEAK_RATE_FACTOR = 1.875
PEAK_ACC_FACTOR = 10.0 / math.sqrt(3.0)
# tau of the pose's extreme acceleration, extreme rate and extreme deceleration.
PEAK_TAUS = (0.5 - math.sqrt(3.0) / 6.0, 0.5, 0.5 + math.sqrt(3.0) / 6.0)
# A move is seen at tau = k / 64 besides its peaks, whatever a grid's step: a move shorter
# than one step is still resolved. Between these points a leg's speed peak is missed by at
# most about 8 (1/128)^2 = 0.05 % (the curvature of s' at its peak, 15 / 1.875 = 8).
MOVE_FEATURE_POINTS = 65


def quintic_step(
    t_s: np.ndarray, t0_s: float, t1_s: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """C2 step from 0 at ``t0_s`` to 1 at ``t1_s`` (t1 < t0 gives a falling step).

    Returns ``(w, dw/dt, d2w/dt2)``, each shaped like ``t_s`` (1/s and 1/s^2 for the
    derivatives). Outside the interval w holds 0 or 1 with zero derivatives; because s' and
    s'' vanish at both ends, clamping the normalised time is all it takes.
    """
    span_s = t1_s - t0_s
    tau = np.clip((t_s - t0_s) / span_s, 0.0, 1.0)
    tau2 = tau * tau
    w = tau2 * tau * (10.0 + tau * (-15.0 + 6.0 * tau))
    dw = tau2 * (30.0 + tau * (-60.0 + 30.0 * tau)) / span_s
    ddw = tau * (60.0 + tau * (-180.0 + 120.0 * tau)) / (span_s * span_s)
    return w, dw, ddw


def _pose_vector(pose: np.ndarray, what: str) -> np.ndarray:
    value = np.array(pose, dtype=np.float64)  # a copy: it is made read-only below
    if value.shape != (6,) or not np.isfinite(value).all():
        raise TrajectoryError(
            f"{what}: found {value.tolist()!r}, expected 6 finite numbers "
            "[x, y, z, alpha, beta, gamma] in m and rad"
        )
    return value


class MinimumJerkMove:
    """Minimum-jerk move from ``start_pose`` to ``end_pose`` (name "ptp").

    The pose holds ``start_pose`` until ``start_s``, moves along
    ``start + (end - start) s(tau)`` with ``tau = (t - start_s) / duration_s`` and
    ``s = 10 tau^3 - 15 tau^4 + 6 tau^5`` (zero rate and acceleration at both ends), then
    holds ``end_pose``. Derivatives are analytic.

    Args:
        start_pose, end_pose: (6,) poses, m and rad.
        duration_s: time of the move itself, s (> 0).
        start_s: hold before the move, s (>= 0).
        hold_after_s: hold after the move, s (>= 0).

    Note: the trajectory's ``duration_s`` attribute is the whole span,
    ``start_s + move_s + hold_after_s``; the move time alone is ``move_s``.
    """

    name = "ptp"

    def __init__(
        self,
        start_pose: np.ndarray,
        end_pose: np.ndarray,
        duration_s: float,
        start_s: float = 0.0,
        hold_after_s: float = 0.0,
        source: str = "MinimumJerkMove",
    ):
        self.start_pose = _pose_vector(start_pose, "start_pose")
        self.end_pose = _pose_vector(end_pose, "end_pose")
        self.move_s = check_duration(duration_s)
        for what, value in (("start_s", start_s), ("hold_after_s", hold_after_s)):
            if not (math.isfinite(value) and value >= 0.0):
                raise TrajectoryError(f"{what}: found {value!r}, expected a finite time >= 0 s")
        self.start_s = float(start_s)
        self.hold_after_s = float(hold_after_s)
        with np.errstate(over="ignore", divide="ignore"):   # an overflow is beyond a bound
            peaks = self.peak_rate(), self.peak_acc()
        check_move((self.start_pose, self.end_pose), *peaks,
                   {"start_s": self.start_s, "duration_s": self.move_s,
                    "hold_after_s": self.hold_after_s}, source)
        # Read-only so that peaks and samples keep describing the move that was built.
        self.start_pose.flags.writeable = False
        self.end_pose.flags.writeable = False

    @property
    def duration_s(self) -> float:
        """Hold before, move, and hold after, s."""
        return self.start_s + self.move_s + self.hold_after_s

    @property
    def displacement(self) -> np.ndarray:
        """(6,) ``end_pose - start_pose``, m and rad."""
        return self.end_pose - self.start_pose

    def peak_rate(self) -> np.ndarray:
        """(6,) largest |pose rate| per axis, m/s and rad/s: 1.875 |D| / T, at mid-move."""
        return PEAK_RATE_FACTOR * np.abs(self.displacement) / self.move_s

    def peak_acc(self) -> np.ndarray:
        """(6,) largest |pose acceleration| per axis, m/s^2 and rad/s^2: 5.7735 |D| / T^2."""
        # Divided twice, not by T^2: a T whose square underflows gives inf, not 0/0 = NaN.
        return PEAK_ACC_FACTOR * np.abs(self.displacement) / self.move_s / self.move_s

    # The feature times resolve the whole move (see the Trajectory protocol).
    highest_frequency_hz = 0.0

    def feature_times(self) -> np.ndarray:
        """(67,) times, s: the move at tau = k / 64 and at its pose peaks ``PEAK_TAUS``.

        The pose's peak rate and accelerations are exactly at these instants; the legs'
        (l_dot = J(X) X_dot) peak near them, not exactly at them.
        """
        tau = np.union1d(np.linspace(0.0, 1.0, MOVE_FEATURE_POINTS), PEAK_TAUS)
        return self.start_s + self.move_s * tau

    def sample(self, t_s: np.ndarray | float) -> TrajectorySample:
        """Pose, rate and acceleration at the times ``t_s`` (s; scalar or (N,))."""
        t = as_times(t_s)
        s, ds, dds = quintic_step(t, self.start_s, self.start_s + self.move_s)
        d = self.displacement
        return TrajectorySample(
            t_s=t,
            # Weighted sum rather than start + s d: exactly start_pose at s = 0, end_pose at 1.
            pose=(1.0 - s)[:, None] * self.start_pose + s[:, None] * self.end_pose,
            pose_rate=ds[:, None] * d,
            pose_acc=dds[:, None] * d,
        )

    def __repr__(self) -> str:
        return (
            f"MinimumJerkMove(start_pose={self.start_pose.tolist()}, "
            f"end_pose={self.end_pose.tolist()}, duration_s={self.move_s}, "
            f"start_s={self.start_s}, hold_after_s={self.hold_after_s})"
        )
