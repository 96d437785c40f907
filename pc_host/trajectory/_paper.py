"""The paper's tracking experiment, eq. (10), as printed and with blended ends.

Eq. (10), for 0.2 <= t <= 12 s and zero otherwise::

    x = 0.03 cos(0.54 pi t) m              alpha = 0
    y = 0.03 sin(0.56 pi t) m              beta  = 4 deg sin(0.86 pi t)
    z = 0.02 / (1 + 2t) sin(2 pi t (0.1 + 11t) / 12.5) m
                                           gamma = 5 deg sin(0.74 pi t)

z is a chirp: its phase rate grows to about 133 rad/s (21 Hz) at 12 s while its amplitude
falls to 0.8 mm, so it dominates the accelerations (about 14 m/s^2 near 12 s).
"""

from __future__ import annotations

import math

import numpy as np

from ._ptp import quintic_step
from ._sample import TrajectoryError, TrajectorySample, as_times, check_duration

WINDOW_START_S = 0.2
WINDOW_END_S = 12.0

_XY_AMP_M = 0.03
_X_RAD_S = 0.54 * math.pi
_Y_RAD_S = 0.56 * math.pi
_Z_AMP_M = 0.02
_Z_PHASE_RAD_S = 2.0 * math.pi / 12.5  # phase = _Z_PHASE_RAD_S (0.1 t + 11 t^2)
_BETA_AMP_RAD = math.radians(4.0)
_BETA_RAD_S = 0.86 * math.pi
_GAMMA_AMP_RAD = math.radians(5.0)
_GAMMA_RAD_S = 0.74 * math.pi


def paper_motion(t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eq. (10) without its time window, with analytic derivatives.

    Args:
        t: (N,) times in s, > -0.5 (z has a pole at t = -0.5).

    Returns:
        ``(pose, rate, acc)``, each (N, 6) in m, rad and their per-second derivatives.
    """
    pose = np.zeros((t.size, 6))
    rate = np.zeros((t.size, 6))
    acc = np.zeros((t.size, 6))

    u = _X_RAD_S * t
    pose[:, 0] = _XY_AMP_M * np.cos(u)
    rate[:, 0] = -_XY_AMP_M * _X_RAD_S * np.sin(u)
    acc[:, 0] = -_X_RAD_S * _X_RAD_S * pose[:, 0]

    for axis, amp, omega in (
        (1, _XY_AMP_M, _Y_RAD_S),
        (4, _BETA_AMP_RAD, _BETA_RAD_S),
        (5, _GAMMA_AMP_RAD, _GAMMA_RAD_S),
    ):
        u = omega * t
        pose[:, axis] = amp * np.sin(u)
        rate[:, axis] = amp * omega * np.cos(u)
        acc[:, axis] = -omega * omega * pose[:, axis]

    # z = a(t) sin(phi(t)): a decaying amplitude times a chirp.
    inv = 1.0 / (1.0 + 2.0 * t)
    a = _Z_AMP_M * inv
    da = -2.0 * _Z_AMP_M * inv * inv
    dda = 8.0 * _Z_AMP_M * inv * inv * inv
    phi = _Z_PHASE_RAD_S * t * (0.1 + 11.0 * t)
    dphi = _Z_PHASE_RAD_S * (0.1 + 22.0 * t)
    ddphi = _Z_PHASE_RAD_S * 22.0
    sin_p, cos_p = np.sin(phi), np.cos(phi)
    pose[:, 2] = a * sin_p
    rate[:, 2] = da * sin_p + a * dphi * cos_p
    acc[:, 2] = (
        dda * sin_p
        + 2.0 * da * dphi * cos_p
        + a * (ddphi * cos_p - dphi * dphi * sin_p)
    )
    return pose, rate, acc


def _highest_hz(duration_s: float) -> float:
    """The highest frequency in eq. (10) up to ``duration_s``, Hz: z's chirp, whose
    frequency (0.1 + 22 t) / 12.5 Hz grows to 21.1 Hz at 12 s, beyond the others' 0.43 Hz."""
    t = min(max(duration_s, WINDOW_START_S), WINDOW_END_S)
    chirp_hz = _Z_PHASE_RAD_S * (0.1 + 22.0 * t) / (2.0 * math.pi)
    return max(chirp_hz, *(w / (2.0 * math.pi) for w in (_X_RAD_S, _Y_RAD_S, _BETA_RAD_S,
                                                          _GAMMA_RAD_S)))


def _within(times: list[float], duration_s: float) -> np.ndarray:
    return np.array([t for t in times if t <= duration_s], dtype=np.float64)


def _window_times(t: np.ndarray) -> np.ndarray:
    # Evaluating the formula only inside the window keeps it away from the pole at -0.5 s;
    # whatever it gives at the clamped times is then masked or weighted to zero.
    return np.clip(t, WINDOW_START_S, WINDOW_END_S)


class PaperTrajectory:
    """Eq. (10) of the paper exactly as printed (name "paper").

    The motion is switched on at 0.2 s and off after 12 s, so the pose itself steps:
    at 0.2 s x by about 28.3 mm, y 10.3 mm, z 3.3 mm, beta 2.1 deg, gamma 2.2 deg; after
    12 s back to zero (x by 1.9 mm, y 23.1 mm, z 0.7 mm, beta 3.4 deg, gamma 1.8 deg).
    ``pose_rate`` and ``pose_acc`` are the analytic derivatives inside the closed window
    [0.2, 12] s and zero outside: the steps (Dirac impulses in the true derivatives) are
    NOT in them.

    Args:
        duration_s: span to sample, s; the default 13 s includes the return step at 12 s.
    """

    name = "paper"

    def __init__(self, duration_s: float = 13.0):
        self.duration_s = check_duration(duration_s)

    @property
    def highest_frequency_hz(self) -> float:
        """z's chirp at the end of the window (21.1 Hz at 12 s), Hz."""
        return _highest_hz(self.duration_s)

    def feature_times(self) -> np.ndarray:
        """The window's edges 0.2 and 12 s (where the pose steps), within duration_s."""
        return _within([WINDOW_START_S, WINDOW_END_S], self.duration_s)

    def sample(self, t_s: np.ndarray | float) -> TrajectorySample:
        """Pose, rate and acceleration at the times ``t_s`` (s; scalar or (N,))."""
        t = as_times(t_s)
        pose, rate, acc = paper_motion(_window_times(t))
        outside = (t < WINDOW_START_S) | (t > WINDOW_END_S)
        for array in (pose, rate, acc):
            array[outside] = 0.0
        return TrajectorySample(t_s=t, pose=pose, pose_rate=rate, pose_acc=acc)

    def __repr__(self) -> str:
        return f"PaperTrajectory(duration_s={self.duration_s})"


class PaperSmoothTrajectory:
    """Eq. (10) blended in and out so that pose, rate and acceleration are continuous
    (name "paper-smooth").

    ``X(t) = w(t) f(t)`` with f the eq. (10) formula without its window and w a C2 quintic
    smoothstep rising 0 -> 1 over [0.2, 0.2 + blend_s] and falling 1 -> 0 over
    [12 - blend_s, 12] s; derivatives by the product rule (X' = w' f + w f',
    X'' = w'' f + 2 w' f' + w f''). Between the blends it equals
    ``PaperTrajectory`` exactly.

    Args:
        blend_s: length of each blend, s (0 < blend_s <= 5.9, so the blends do not overlap).
        duration_s: span to sample, s.
    """

    name = "paper-smooth"

    def __init__(self, blend_s: float = 0.5, duration_s: float = 13.0):
        self.blend_s = check_duration(blend_s, "blend_s")
        if self.blend_s > 0.5 * (WINDOW_END_S - WINDOW_START_S):
            raise TrajectoryError(
                f"blend_s: found {blend_s!r}, expected at most "
                f"{0.5 * (WINDOW_END_S - WINDOW_START_S):g} s so that the blends do not overlap"
            )
        self.duration_s = check_duration(duration_s)

    @property
    def highest_frequency_hz(self) -> float:
        """z's chirp (21.1 Hz at 12 s) or, if faster, one blend per period, Hz."""
        return max(_highest_hz(self.duration_s), 1.0 / self.blend_s)

    def feature_times(self) -> np.ndarray:
        """The blends' ends (0.2, 0.2 + blend_s, 12 - blend_s, 12 s), within duration_s."""
        return _within([WINDOW_START_S, WINDOW_START_S + self.blend_s,
                        WINDOW_END_S - self.blend_s, WINDOW_END_S], self.duration_s)

    def sample(self, t_s: np.ndarray | float) -> TrajectorySample:
        """Pose, rate and acceleration at the times ``t_s`` (s; scalar or (N,))."""
        t = as_times(t_s)
        f, df, ddf = paper_motion(_window_times(t))
        rise, drise, ddrise = quintic_step(t, WINDOW_START_S, WINDOW_START_S + self.blend_s)
        fall, dfall, ddfall = quintic_step(t, WINDOW_END_S, WINDOW_END_S - self.blend_s)
        # The blends do not overlap (one of rise, fall is 1 wherever the other moves), so
        # w = rise + fall - 1. Outside [0.2, 12] s w, w', w'' are 0: the clamped f never shows.
        w = (rise + fall - 1.0)[:, None]
        dw = (drise + dfall)[:, None]
        ddw = (ddrise + ddfall)[:, None]
        return TrajectorySample(
            t_s=t,
            pose=w * f,
            pose_rate=dw * f + w * df,
            pose_acc=ddw * f + 2.0 * dw * df + w * ddf,
        )

    def __repr__(self) -> str:
        return f"PaperSmoothTrajectory(blend_s={self.blend_s}, duration_s={self.duration_s})"
