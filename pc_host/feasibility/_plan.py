"""Which instants a check must see: the sampling rule of ``check_trajectory``.

A check looks at the trajectory on a uniform grid and at the trajectory's feature times:

- the grid runs from 0 to the end, which is always a sample (``uniform_grid``), at the
  highest of: the rate asked for; the servo rate 1 / ``dsp.period_ns`` (one setpoint per
  servo period is what the DSP receives, so a coarser grid would skip setpoints the machine
  is commanded to follow); and ``MIN_SAMPLES_PER_PERIOD`` samples per period of the
  trajectory's ``highest_frequency_hz`` (a sinusoid sampled N times a period shows at least
  cos(pi / N) of its peak: 98.8 % for N = 20);
- the feature times are the instants a grid could step over (a move's analytic peaks and
  65 points across it, a recording's rows, the corners of a piecewise definition), less
  those the grid samples anyway.

A rate that would need more than ``MAX_CHECK_SAMPLES`` samples is refused.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pc_host.trajectory import (
    MAX_SAMPLES,
    Trajectory,
    TrajectoryError,
    TrajectorySample,
    UniformGrid,
    check_rate,
    uniform_grid,
)
from shared.config import Config

MIN_SAMPLES_PER_PERIOD = 20
# The check holds one chunk at a time, so its cap is time, not memory: 1e8 samples (28 h at
# 1 kHz) take about 10 minutes here (scripts/bench_feasibility.py measures 1e7).
MAX_CHECK_SAMPLES = 10 * MAX_SAMPLES


@dataclass(frozen=True, eq=False)
class SamplingPlan:
    """The grid and the extra instants (M,) s, sorted, in [0, duration_s], of one check,
    with notes saying why the grid's rate is what it is when it is not the rate asked."""

    grid: UniformGrid
    feature_times: np.ndarray
    notes: tuple[str, ...]


def servo_rate_hz(config: Config) -> float:
    """The DSP's setpoint rate 1 / ``dsp.period_ns``, Hz."""
    return 1e9 / config.dsp.period_ns


def plan_sampling(config: Config, traj: Trajectory, rate_hz: float | None = None,
                  max_samples: int = MAX_CHECK_SAMPLES) -> SamplingPlan:
    """The instants at which ``check_trajectory`` looks at ``traj`` (see the module's rule).

    Args:
        rate_hz: the grid rate asked for, Hz; None for the lowest the rule allows.
        max_samples: the most samples the caller can take (the grid and the feature times).

    Raises:
        TrajectoryError: a rate that is not finite and > 0, or more than ``max_samples``.
    """
    asked = None if rate_hz is None else check_rate(rate_hz)
    servo_hz = servo_rate_hz(config)
    if not (hasattr(traj, "highest_frequency_hz") and hasattr(traj, "feature_times")):
        raise TrajectoryError(f"{traj.name}: found no highest_frequency_hz or feature_times(), "
                              "expected both (pc_host.trajectory.Trajectory): without them "
                              "a check cannot know what a grid would step over")
    fastest_hz = float(traj.highest_frequency_hz)
    if not (math.isfinite(fastest_hz) and fastest_hz >= 0.0):
        raise TrajectoryError(f"{traj.name}: highest_frequency_hz: found {fastest_hz!r}, "
                              "expected a finite frequency >= 0 Hz")
    resolve_hz = MIN_SAMPLES_PER_PERIOD * fastest_hz
    rate = max(servo_hz, resolve_hz, asked or 0.0)
    notes = []
    if asked is None and rate > servo_hz or asked is not None and rate > asked:
        why = (f"{MIN_SAMPLES_PER_PERIOD} samples per period of its fastest motion "
               f"({fastest_hz:.4g} Hz)" if rate > servo_hz else
               "the servo rate 1/dsp.period_ns (every setpoint the DSP receives)")
        instead = "" if asked is None else f", not at the {asked:g} Hz asked"
        notes.append(f"sampled at {rate:g} Hz{instead}: {why}")
    grid = uniform_grid(traj.duration_s, rate, traj.name, max_samples)
    times = np.unique(np.asarray(traj.feature_times(), dtype=np.float64).ravel())
    times = times[(times >= 0.0) & (times <= traj.duration_s)]
    extra = _off_grid(times, grid)
    if grid.count + extra.size > max_samples:
        raise TrajectoryError(f"{traj.name}: found {grid.count} grid and {extra.size} feature "
                              f"samples, expected at most {max_samples:.0e} in all")
    return SamplingPlan(grid, extra, tuple(notes))


@dataclass(frozen=True, eq=False)
class CheckedSample:
    """What a check sees of a trajectory, held whole and in time order: ``sample`` (N
    instants, the grid's and the feature times merged), ``uniform`` (N,) bool, True where
    the instant is on the grid (the RMS weighs only those), the grid's ``rate_hz`` and the
    plan's ``notes``."""

    sample: TrajectorySample
    uniform: np.ndarray
    rate_hz: float
    notes: tuple[str, ...]


def sample_as_checked(config: Config, traj: Trajectory, rate_hz: float | None = None,
                      max_samples: int = MAX_SAMPLES) -> CheckedSample:
    """``traj`` sampled at the instants ``check_trajectory`` sees (``plan_sampling``), for a
    command that writes or sums every sample (``spm ik``, ``spm dynamics``): one sampling
    rule for every command, so that a move too short for the grid is seen by all of them
    alike. Held in memory, so at most ``max_samples`` (TrajectoryError beyond)."""
    plan = plan_sampling(config, traj, rate_hz, max_samples)
    t = np.concatenate([plan.grid.times(), plan.feature_times])
    uniform = np.zeros(t.size, dtype=bool)
    uniform[:plan.grid.count] = True
    order = np.argsort(t, kind="stable")
    return CheckedSample(traj.sample(t[order]), uniform[order], plan.grid.rate_hz, plan.notes)


def _off_grid(times: np.ndarray, grid: UniformGrid) -> np.ndarray:
    """``times`` less those the grid samples already (a CSV's rows at the grid's rate): the
    same instant gives the same values, so it could not change a finding."""
    k = np.rint(times * grid.rate_hz)
    lattice = grid.count - int(grid.end_appended)
    on = (k < lattice) & (k / grid.rate_hz == times)   # as UniformGrid.times computes them
    if grid.end_appended:
        on |= times == grid.duration_s
    return times[~on]
