"""Names that users see: leg numbers and pose axes.

Users count legs 1..6 (messages, CSV columns, fault arguments, config items); inside, arrays
are indexed 0..5. ``leg_label`` and ``leg_index`` are the only crossings between the two, so a
message never says "leg 0" and an argument is never off by one.
"""

from __future__ import annotations

import math
import operator

from shared.records import N_LEGS

# Pose X = [x, y, z, alpha, beta, gamma] of the upper centroid relative to its neutral
# position; alpha, beta, gamma rotate about x, y, z (R = Rz(gamma) Ry(beta) Rx(alpha)).
POSE_AXES = ("x", "y", "z", "alpha", "beta", "gamma")
POSE_UNITS = ("m", "m", "m", "rad", "rad", "rad")
# How a pose and a pose error are shown (the paper's Figs. 3 and 4): (factor from the SI
# value, unit) per axis.
POSE_DISPLAY = ((1e3, "mm"),) * 3 + ((math.degrees(1.0), "deg"),) * 3
POSE_ERROR_DISPLAY = ((1e6, "um"),) * 3 + ((1e3 * math.degrees(1.0), "mdeg"),) * 3


def leg_label(index: int) -> int:
    """The user's number 1..6 of the leg at array index ``index`` (0..5)."""
    i = _integer(index, "leg index")
    if not 0 <= i < N_LEGS:
        raise ValueError(f"leg index: found {index!r}, expected 0..{N_LEGS - 1}")
    return i + 1


def leg_index(number: int, item: str = "leg") -> int:
    """The array index 0..5 of the leg the user numbers ``number`` (1..6).

    ``item`` names the argument or key in the message, e.g. ``plant.faults.amplifier.leg``.
    """
    n = _integer(number, item)
    if not 1 <= n <= N_LEGS:
        raise ValueError(f"{item}: found {number!r}, expected 1..{N_LEGS}")
    return n - 1


def leg_names(prefix: str) -> list[str]:
    """Column names of the six legs in the user's numbering: ['l1', ..., 'l6']."""
    return [f"{prefix}{leg_label(i)}" for i in range(N_LEGS)]


def _integer(value, item: str) -> int:
    # operator.index takes ints and numpy integers and refuses 2.7 and "3" (int() would
    # silently make 2.7 leg 2); bool is an int subclass but never means a leg.
    if isinstance(value, bool):
        raise ValueError(f"{item}: found {value!r}, expected an integer")
    try:
        return operator.index(value)
    except TypeError:
        raise ValueError(f"{item}: found {value!r}, expected an integer") from None
