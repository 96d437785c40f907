"""What every trajectory returns, the protocol it follows, and uniform sampling.

A trajectory is a pure function of time: it reads no clock, and ``sample`` may be called with
any times in any order. Pose ``X = [x, y, z, alpha, beta, gamma]`` is that of the upper
centroid relative to its neutral position (z relative to the neutral height too), in m and
rad; alpha, beta, gamma are rotations about x, y, z.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from shared.errors import SpmError

# A product duration_s * rate_hz that should be an integer can come out a few ulps below it
# (0.29 s * 100 Hz = 28.999999999999996); this much slack keeps the last sample.
_UNIFORM_SLACK = 1e-9

# Ten million samples (10^4 s at 1 kHz) hold ~1.5 GB of pose and derivatives: more is a
# mistake in the rate or the duration, not a job.
MAX_SAMPLES = 10_000_000


class TrajectoryError(SpmError, ValueError):
    """A trajectory that cannot be built or sampled: bad file, spec or argument.

    Messages name the item, what was found and what was expected, e.g.
    ``run.csv: row 7, column 'x': found 'abc', expected a number``.
    """


@dataclass(frozen=True, eq=False)
class TrajectorySample:
    """Pose and its first two time derivatives at N times.

    Attributes (all numpy float64):
        t_s: (N,) sample times, s.
        pose: (N, 6) ``[x, y, z, alpha, beta, gamma]``, m and rad.
        pose_rate: (N, 6) time derivative of ``pose``, m/s and rad/s.
        pose_acc: (N, 6) second time derivative of ``pose``, m/s^2 and rad/s^2.

    The angle rates are derivatives of the three angles, not the angular velocity vector.
    """

    t_s: np.ndarray
    pose: np.ndarray
    pose_rate: np.ndarray
    pose_acc: np.ndarray

    def __post_init__(self) -> None:
        t_s = np.asarray(self.t_s, dtype=np.float64)
        if t_s.ndim != 1:
            raise TrajectoryError(f"t_s: found shape {t_s.shape}, expected (N,)")
        object.__setattr__(self, "t_s", t_s)
        for field in ("pose", "pose_rate", "pose_acc"):
            value = np.asarray(getattr(self, field), dtype=np.float64)
            if value.shape != (t_s.size, 6):
                raise TrajectoryError(
                    f"{field}: found shape {value.shape}, expected ({t_s.size}, 6)"
                )
            object.__setattr__(self, field, value)

    def __len__(self) -> int:
        return self.t_s.size


@runtime_checkable
class Trajectory(Protocol):
    """A commanded pose as a function of time.

    ``name`` identifies the kind ("paper", "ptp", ...); ``duration_s`` is the time after which
    nothing new happens (sampling ``[0, duration_s]`` shows the whole motion). ``sample``
    is vectorised: a (N,) array of times in s gives N samples, a scalar gives N = 1.

    What a check must sample to see the whole motion (``pc_host.feasibility``):
    ``feature_times()`` (M,) are the instants, s, in [0, duration_s], that a uniform grid
    could step over: rows of a recording, corners of a piecewise definition, the analytic
    peaks of a move (with enough points across a short move to resolve it); between them
    the motion is smooth at ``highest_frequency_hz`` (Hz) at most, so a grid of several
    samples per period of it sees the rest. 0 Hz: the feature times alone resolve the motion.
    """

    @property
    def name(self) -> str: ...

    @property
    def duration_s(self) -> float: ...

    def sample(self, t_s: np.ndarray | float) -> TrajectorySample: ...

    @property
    def highest_frequency_hz(self) -> float: ...

    def feature_times(self) -> np.ndarray: ...


def as_times(t_s: np.ndarray | float) -> np.ndarray:
    """Times in s as a (N,) float64 array; a scalar becomes N = 1."""
    t = np.atleast_1d(np.asarray(t_s, dtype=np.float64))
    if t.ndim != 1:
        raise TrajectoryError(f"t_s: found shape {t.shape}, expected a scalar or (N,)")
    if not np.isfinite(t).all():
        raise TrajectoryError("t_s: found a NaN or infinite time, expected finite seconds")
    return t


def check_duration(duration_s: float, what: str = "duration_s") -> float:
    """``duration_s`` as a float, if finite and > 0 s."""
    value = float(duration_s)
    if not (math.isfinite(value) and value > 0.0):
        raise TrajectoryError(f"{what}: found {duration_s!r}, expected a finite time > 0 s")
    return value


def check_rate(rate_hz: float) -> float:
    """``rate_hz`` as a float, if finite and > 0 Hz."""
    rate = float(rate_hz)
    if not (math.isfinite(rate) and rate > 0.0):
        raise TrajectoryError(f"rate_hz: found {rate_hz!r}, expected a finite rate > 0 Hz")
    return rate


@dataclass(frozen=True)
class UniformGrid:
    """The times ``t_k = k / rate_hz``, k = 0, 1, ..., up to and including ``duration_s``; when
    the rate does not divide the duration, ``duration_s`` itself is the last time, so the end
    of the motion is always a sample (the last step is then shorter than 1 / rate_hz).

    ``times(start, stop)`` gives the times of indices ``start <= k < stop`` (s, float64), so
    that a long grid can be sampled chunk by chunk. Build one with ``uniform_grid``.
    """

    duration_s: float
    rate_hz: float
    count: int          # number of times, the end included
    end_appended: bool  # the last time is duration_s, off the k / rate_hz lattice

    def times(self, start: int = 0, stop: int | None = None) -> np.ndarray:
        stop = self.count if stop is None else min(stop, self.count)
        t = np.arange(start, stop, dtype=np.float64) / self.rate_hz
        if self.end_appended and start < stop == self.count:
            t[-1] = self.duration_s
        return t


def uniform_grid(duration_s: float, rate_hz: float, what: str = "trajectory",
                 max_samples: int = MAX_SAMPLES) -> UniformGrid:
    """The ``UniformGrid`` over [0, duration_s] at ``rate_hz``; ``what`` names the motion in
    errors (a bad rate, more than ``max_samples`` times)."""
    rate = check_rate(rate_hz)
    duration = float(duration_s)
    periods = duration * rate
    count, end_appended = 0, False
    if math.isfinite(periods):
        slack = _UNIFORM_SLACK * max(1.0, periods)
        last = math.floor(periods + slack)
        end_appended = periods - last > slack
        count = last + 1 + int(end_appended)
    if not 0 < count <= max_samples:
        raise TrajectoryError(
            f"{what}: found {duration:g} s at {rate:g} Hz "
            f"({periods + 1:.3g} samples), expected at most {max_samples:.0e} samples")
    return UniformGrid(duration, rate, count, end_appended)


def sample_uniform(traj: Trajectory, rate_hz: float) -> TrajectorySample:
    """Sample ``traj`` on ``uniform_grid(traj.duration_s, rate_hz)``: t = k / rate_hz up to
    and including duration_s, which is always the last sample.

    Times are an integer index divided by the rate, so the k-th time carries one rounding
    error, not the k accumulated by adding a period.
    """
    return traj.sample(uniform_grid(traj.duration_s, rate_hz, traj.name).times())
