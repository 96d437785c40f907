"""Is a trajectory feasible on this machine? The check users trust before they move it.

``check_trajectory(config, traj, rate_hz)`` samples the trajectory as ``plan_sampling``
says (a uniform grid at the servo rate at least, its end included, fine enough for the
trajectory's fastest motion, plus the feature times a grid could step over: a minimum-jerk
move's analytic peaks, a recording's rows) and compares, sample by sample:

- the leg lengths with the stroke, the leg speed and acceleration with the actuator's limits,
  the Jacobian's 1-norm condition with the FK's singularity limit;
- the nominal model's actuator forces (``shared.dynamics.DynamicsModel``): peak |u| per leg
  with the peak force, RMS u per leg over the run with the rated (continuous) force.

Every one of them is a violation when exceeded, and so is any NaN (a singular pose).
Position steps are notes, not violations. The work goes in chunks of ``CHUNK_SAMPLES``, so
memory does not grow with the trajectory. ``check_samples`` checks given samples as they
are. No printing: ``spm check`` renders the report; the host loop can call it before a job.
"""

from ._check import CHUNK_SAMPLES, check_samples, check_trajectory
from ._plan import (
    MAX_CHECK_SAMPLES,
    MIN_SAMPLES_PER_PERIOD,
    CheckedSample,
    SamplingPlan,
    plan_sampling,
    sample_as_checked,
    servo_rate_hz,
)
from ._report import QUANTITIES, FeasibilityReport, Finding, format_time
from ._tally import MAX_STEP_NOTES, STEP_TOLERANCE_M

__all__ = [
    "CHUNK_SAMPLES",
    "MAX_CHECK_SAMPLES",
    "MAX_STEP_NOTES",
    "MIN_SAMPLES_PER_PERIOD",
    "QUANTITIES",
    "STEP_TOLERANCE_M",
    "FeasibilityReport",
    "Finding",
    "CheckedSample",
    "SamplingPlan",
    "check_samples",
    "check_trajectory",
    "format_time",
    "plan_sampling",
    "sample_as_checked",
    "servo_rate_hz",
]
