"""Physical bounds on trajectory values, judged before any maths.

A finite number can still be no motion at all: x = 1e200 m in a CSV ended in a
ZeroDivisionError deep in the dynamics, 1e308 overflowed the finite differences and was
blamed on rows too close in time, and ``spm ik`` wrote inf. Like the configuration's
magnitudes (``shared.config``: lengths within 100 m), trajectory values get bounds that are
generous (no motion platform moves 10 km/s or turns further than a full turn from neutral)
but finite, so that every square and product the kinematics and dynamics form stays far
from overflow, and a value beyond them is named with its row and column.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from shared.config import LENGTH_MAX_M
from shared.names import POSE_AXES
from shared.options import DURATION_MAX_S

from ._sample import TrajectoryError

POSITION_MAX_M = LENGTH_MAX_M       # |x|, |y|, |z|: the config's largest machine
ANGLE_MAX_RAD = 2.0 * math.pi       # |alpha|, |beta|, |gamma|: a full turn
SPEED_MAX_MPS = 1e4                 # |dx| ..: ten kilometres a second
ANGULAR_RATE_MAX_RAD_S = 1e4        # |dalpha| ..
ACC_MAX_MPS2 = 1e8                  # |ddx| ..
ANGULAR_ACC_MAX_RAD_S2 = 1e8        # |ddalpha| ..
TIME_MAX_S = DURATION_MAX_S         # a trajectory's times, as a command line's durations

# (bound, unit) of each column of pose, rate and acceleration, in POSE_AXES order.
POSE_BOUNDS = ((POSITION_MAX_M, "m"),) * 3 + ((ANGLE_MAX_RAD, "rad"),) * 3
RATE_BOUNDS = ((SPEED_MAX_MPS, "m/s"),) * 3 + ((ANGULAR_RATE_MAX_RAD_S, "rad/s"),) * 3
ACC_BOUNDS = ((ACC_MAX_MPS2, "m/s^2"),) * 3 + ((ANGULAR_ACC_MAX_RAD_S2, "rad/s^2"),) * 3
KINDS = {"": ("pose", POSE_BOUNDS), "d": ("rate", RATE_BOUNDS),
         "dd": ("acceleration", ACC_BOUNDS)}


def _split(column: str) -> tuple[str, int]:
    """('', 'd' or 'dd', the axis index) of a column named as POSE_AXES with its prefix."""
    axis = column.lstrip("d")
    return column[: len(column) - len(axis)], POSE_AXES.index(axis)


def expected(column: str) -> str:
    """What ``column`` ('x', 'dbeta', 'ddz', 't') may hold, for a message."""
    if column == "t":
        return f"a time <= {TIME_MAX_S:g} s"
    prefix, axis = _split(column)
    what, bounds = KINDS[prefix]
    bound, unit = bounds[axis]
    article = "an" if what[0] in "aeiou" else "a"
    return f"{article} {what} within +-{bound:g} {unit} (a trajectory's physical bound)"


def bound_problems(columns: Sequence[str], values: np.ndarray) -> list[tuple[int, int]]:
    """(row, column index) of the first value beyond its bound (or not finite) in each
    column of ``values`` (N, len(columns)), named as in POSE_AXES with '', 'd', 'dd' before
    them ('t' allowed), in column order."""
    limits = np.array([_bound(name) for name in columns])
    with np.errstate(invalid="ignore"):
        bad = ~(np.abs(values) <= limits)           # NaN is bad too
    found = []
    for col in np.flatnonzero(bad.any(axis=0)):
        found.append((int(np.argmax(bad[:, col])), int(col)))
    return found


def _bound(column: str) -> float:
    if column == "t":
        return TIME_MAX_S
    prefix, axis = _split(column)
    return KINDS[prefix][1][axis][0]


def check_move(poses: Sequence[np.ndarray], peak_rate: np.ndarray, peak_acc: np.ndarray,
               times: dict[str, float], what: str) -> None:
    """TrajectoryError naming every axis of a move (``what``, e.g. the spec) whose poses
    (each (6,): its start and end), peak rate (6,) or peak acceleration (6,) is beyond its
    bound, and every time of ``times`` ({name: s}) beyond TIME_MAX_S; one line each."""
    lines = []
    rows = [("", p, "") for p in poses] + [("d", peak_rate, " at its peak"),
                                           ("dd", peak_acc, " at its peak")]
    for prefix, values, when in rows:
        names = [prefix + axis for axis in POSE_AXES]
        for _, col in bound_problems(names, np.asarray(values, float)[None, :]):
            lines.append(f"{what}: {names[col]}{when}: found {float(values[col]):.6g} "
                         f"{KINDS[prefix][1][col][1]}, expected {expected(names[col])}")
    for name, value in times.items():
        if not value <= TIME_MAX_S:
            lines.append(f"{what}: {name}: found {value!r} s, expected {expected('t')}")
    if lines:
        raise TrajectoryError("\n".join(lines))
