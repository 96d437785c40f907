"""Commanded trajectories of the upper platform: pure functions of time, no clocks.

Every trajectory gives ``TrajectorySample``s of pose ``[x, y, z, alpha, beta, gamma]``
(m, rad; relative to the neutral pose) and its first two time derivatives at any times:

- ``PaperTrajectory``: eq. (10) of the paper as printed, steps included;
- ``PaperSmoothTrajectory``: the same motion blended in and out, C2 everywhere;
- ``CsvTrajectory``: rows of a CSV file, derivatives given or by finite differences;
- ``MinimumJerkMove``: a quintic point-to-point move;
- ``load_trajectory``: one of the above from a text spec ("paper", "ptp:x=20mm,T=2", ...);
- ``uniform_grid`` / ``sample_uniform``: times k / rate up to and including the end.
"""

from ._csv import CsvTrajectory
from ._paper import PaperSmoothTrajectory, PaperTrajectory
from ._ptp import MinimumJerkMove
from ._sample import (
    MAX_SAMPLES,
    Trajectory,
    TrajectoryError,
    TrajectorySample,
    UniformGrid,
    check_rate,
    sample_uniform,
    uniform_grid,
)
from ._spec import load_trajectory

__all__ = [
    "MAX_SAMPLES",
    "CsvTrajectory",
    "MinimumJerkMove",
    "PaperSmoothTrajectory",
    "PaperTrajectory",
    "Trajectory",
    "TrajectoryError",
    "TrajectorySample",
    "UniformGrid",
    "check_rate",
    "load_trajectory",
    "sample_uniform",
    "uniform_grid",
]
