"""The check itself: the trajectory chunk by chunk through the kinematics, the conditioning
and the nominal dynamics, into a ``Tally``."""

from __future__ import annotations

from collections.abc import Callable

from pc_host.trajectory import Trajectory, TrajectorySample
from shared.config import Config
from shared.dynamics import DynamicsModel
from shared.geometry import condition_number, jacobian
from shared.kinematics import Kinematics

from ._plan import plan_sampling
from ._report import FeasibilityReport
from ._tally import Tally

# Samples evaluated at once: large enough that numpy's per-call cost is small, small enough
# that a chunk's work arrays (the (n, 6, 6) Jacobians above all) stay near 100 MB.
CHUNK_SAMPLES = 100_000

Progress = Callable[[int, int], None]   # (samples done, samples in all)


class _Evaluator:
    """Everything the check needs of the samples at a set of instants."""

    def __init__(self, config: Config, tally: Tally) -> None:
        self._geometry = config.geometry
        self._kin = Kinematics(config.geometry)
        self._dyn = DynamicsModel(config.machine)
        self._tally = tally

    def add(self, s: TrajectorySample, uniform: bool) -> None:
        l, ld, ldd = self._kin.leg_motion(s.pose, s.pose_rate, s.pose_acc)
        condition = condition_number(jacobian(self._geometry, s.pose))
        forces = self._dyn.forces(s.pose, s.pose_rate, s.pose_acc)
        self._tally.add(s.t_s, l, ld, ldd, condition, forces, uniform)


def check_trajectory(config: Config, traj: Trajectory, rate_hz: float | None = None, *,
                     chunk_samples: int = CHUNK_SAMPLES,
                     progress: Progress | None = None) -> FeasibilityReport:
    """Check ``traj`` against the limits of ``config``: the stroke, the actuator's speed,
    acceleration, peak and rated (RMS) force, the FK's condition limit.

    Sampled as ``plan_sampling`` says: a uniform grid at ``rate_hz`` or more (the servo rate
    at least; None: the lowest the rule allows), its end included, and the trajectory's
    feature times (a move's analytic peaks, a recording's rows). Forces are the nominal
    model's (``DynamicsModel(config.machine)``); the RMS is over the grid, whose samples are
    uniform in time. Memory is bounded by ``chunk_samples``, not by the trajectory's length;
    ``progress(done, total)`` is called after every chunk.

    Raises:
        TrajectoryError: a rate the rule refuses (see ``plan_sampling``).
    """
    plan = plan_sampling(config, traj, rate_hz)
    grid, extra = plan.grid, plan.feature_times
    total = grid.count + extra.size
    tally = Tally(config)
    evaluate = _Evaluator(config, tally)
    step = _chunk(chunk_samples)
    for start in range(0, grid.count, step):
        evaluate.add(traj.sample(grid.times(start, start + step)), uniform=True)
        if progress is not None:
            progress(min(start + step, grid.count), total)
    for start in range(0, extra.size, step):
        evaluate.add(traj.sample(extra[start:start + step]), uniform=False)
        if progress is not None:
            progress(grid.count + min(start + step, extra.size), total)
    return FeasibilityReport(tuple(tally.findings()), tuple([*plan.notes, *tally.notes()]),
                             grid.rate_hz, grid.count, int(extra.size))


def check_samples(config: Config, sample: TrajectorySample, *,
                  chunk_samples: int = CHUNK_SAMPLES) -> FeasibilityReport:
    """Check exactly the given samples (no grid rule, no feature times): for a caller that
    has its own samples. The RMS force weighs every sample alike."""
    tally = Tally(config)
    evaluate = _Evaluator(config, tally)
    step = _chunk(chunk_samples)
    for start in range(0, len(sample), step):
        part = slice(start, start + step)
        evaluate.add(TrajectorySample(sample.t_s[part], sample.pose[part],
                                      sample.pose_rate[part], sample.pose_acc[part]),
                     uniform=True)
    return FeasibilityReport(tuple(tally.findings()), tuple(tally.notes()))


def _chunk(chunk_samples: int) -> int:
    step = int(chunk_samples)
    if step < 1:
        raise ValueError(f"chunk_samples: found {chunk_samples!r}, expected an integer >= 1")
    return step
