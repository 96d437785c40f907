"""Choosing a trajectory by a short text spec, as typed on a command line or in a config.

Specs::

    paper                         eq. (10) as printed, with its steps at 0.2 s and 12 s
    paper-smooth                  eq. (10) blended in and out over 0.5 s
    path/to/file.csv              a recorded trajectory (see CsvTrajectory)
    ptp:x=20mm,z=10mm,beta=2deg,T=2[,start=0.5][,hold=1]
                                  minimum-jerk move from the neutral pose

In a ptp spec each pose key (x, y, z: m or mm; alpha, beta, gamma: rad or deg) needs its
unit; unnamed axes stay at 0. T is the move time, start the hold before it and hold the
hold after it, in s (the unit "s" is optional). T is required.
"""

from __future__ import annotations

import math
import re

import numpy as np

from shared.names import POSE_AXES

from ._bounds import TIME_MAX_S
from ._csv import CsvTrajectory
from ._paper import PaperSmoothTrajectory, PaperTrajectory
from ._ptp import MinimumJerkMove
from ._sample import Trajectory, TrajectoryError

PTP_PREFIX = "ptp:"
_LENGTH_UNITS = {"m": 1.0, "mm": 1e-3}
_ANGLE_UNITS = {"rad": 1.0, "deg": math.pi / 180.0}
_TIME_UNITS = {"": 1.0, "s": 1.0}
_UNITS = {  # key: (what it is, its units, an example value)
    **{axis: ("a length", _LENGTH_UNITS, "20mm") for axis in POSE_AXES[:3]},
    **{axis: ("an angle", _ANGLE_UNITS, "2deg") for axis in POSE_AXES[3:]},
    **{key: ("a time", _TIME_UNITS, "2") for key in ("T", "start", "hold")},
}
# A number, then the unit letters; float() judges the number, so "1e3mm" and "-.5deg" work.
_VALUE = re.compile(r"\s*([-+0-9.eE]*[0-9.])\s*([A-Za-z]*)\s*")

CHOICES = (
    "'paper', 'paper-smooth', a path ending in .csv, "
    "or 'ptp:KEY=VALUE,...' (e.g. ptp:x=20mm,z=10mm,beta=2deg,T=2)"
)


def _ptp_value(key: str, text: str, spec: str) -> float:
    kind, units, example = _UNITS[key]
    unit_names = " or ".join(repr(unit) for unit in units if unit)
    if "" in units:
        unit_names += " or none"
    expected = f"expected {kind} with unit {unit_names} (e.g. {key}={example})"
    match = _VALUE.fullmatch(text)
    if match is None:
        raise TrajectoryError(f"{spec!r}: key {key!r}: found {text!r}, {expected}")
    number, unit = match.groups()
    if unit not in units:
        found = f"unit {unit!r}" if unit else "no unit"
        raise TrajectoryError(f"{spec!r}: key {key!r}: found {found} in {text!r}, {expected}")
    try:
        value = float(number) * units[unit]
    except ValueError:
        raise TrajectoryError(f"{spec!r}: key {key!r}: found {text!r}, {expected}") from None
    if not math.isfinite(value):
        raise TrajectoryError(f"{spec!r}: key {key!r}: found {text!r}, expected a finite value")
    return value


def parse_ptp(spec: str) -> MinimumJerkMove:
    """A ``MinimumJerkMove`` from the neutral pose, from ``ptp:KEY=VALUE,...``."""
    values: dict[str, float] = {}
    for item in spec[len(PTP_PREFIX):].split(","):
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise TrajectoryError(f"{spec!r}: found item {item!r}, expected KEY=VALUE")
        if key not in _UNITS:
            raise TrajectoryError(
                f"{spec!r}: unknown key {key!r}, expected one of {', '.join(_UNITS)}"
            )
        if key in values:
            raise TrajectoryError(f"{spec!r}: key {key!r} given twice, expected it once")
        values[key] = _ptp_value(key, text, spec)
    if "T" not in values:
        raise TrajectoryError(f"{spec!r}: missing key 'T', expected the move time, e.g. T=2")
    if not 0.0 < values["T"] <= TIME_MAX_S:
        raise TrajectoryError(f"{spec!r}: key 'T': found {values['T']!r}, expected a time > 0 "
                              f"and <= {TIME_MAX_S:g} s")
    for key in ("start", "hold"):
        if not 0.0 <= values.get(key, 0.0) <= TIME_MAX_S:
            raise TrajectoryError(f"{spec!r}: key {key!r}: found {values[key]!r}, expected a "
                                  f"time >= 0 and <= {TIME_MAX_S:g} s")
    return MinimumJerkMove(
        np.zeros(6),
        np.array([values.get(axis, 0.0) for axis in POSE_AXES]),
        values["T"],
        start_s=values.get("start", 0.0),
        hold_after_s=values.get("hold", 0.0),
        source=repr(spec),
    )


def load_trajectory(spec: str) -> Trajectory:
    """The trajectory a spec names; see the module docstring for the syntax.

    Raises:
        TrajectoryError: an unknown spec (the message lists the choices), a bad ptp key or
            value, or a CSV file that cannot be read or used.
    """
    text = spec.strip()
    if text == PaperTrajectory.name:
        return PaperTrajectory()
    if text == PaperSmoothTrajectory.name:
        return PaperSmoothTrajectory()
    if text.startswith(PTP_PREFIX):
        return parse_ptp(text)
    if text.lower().endswith(".csv"):
        return CsvTrajectory.from_file(text)
    raise TrajectoryError(f"unknown trajectory {spec!r}, expected {CHOICES}")
