"""The user's names: legs 1..6 outside, 0..5 inside; the pose axes."""

from __future__ import annotations

import numpy as np
import pytest

from shared.names import N_LEGS, POSE_AXES, POSE_UNITS, leg_index, leg_label, leg_names


def test_leg_numbers_round_trip_both_ways():
    assert [leg_label(i) for i in range(N_LEGS)] == [1, 2, 3, 4, 5, 6]
    assert [leg_index(n) for n in range(1, N_LEGS + 1)] == [0, 1, 2, 3, 4, 5]
    assert leg_index(np.int64(6)) == 5 and leg_label(np.intp(0)) == 1
    assert leg_names("ld") == ["ld1", "ld2", "ld3", "ld4", "ld5", "ld6"]


@pytest.mark.parametrize("number, found, expected", [
    (0, "found 0", "expected 1..6"), (7, "found 7", "expected 1..6"),
    (-1, "found -1", "expected 1..6"), (2.7, "found 2.7", "expected an integer"),
    ("3", "found '3'", "expected an integer"), (True, "found True", "expected an integer"),
])
def test_a_bad_leg_number_names_the_item(number, found, expected):
    with pytest.raises(ValueError, match=f"^plant.faults.amplifier.leg: {found}, {expected}$"):
        leg_index(number, "plant.faults.amplifier.leg")


@pytest.mark.parametrize("index", [-1, 6])
def test_a_bad_leg_index_is_refused(index):
    with pytest.raises(ValueError, match=f"leg index: found {index}, expected 0..5"):
        leg_label(index)


def test_pose_axes_with_their_units():
    assert POSE_AXES == ("x", "y", "z", "alpha", "beta", "gamma")
    assert dict(zip(POSE_AXES, POSE_UNITS)) == {"x": "m", "y": "m", "z": "m", "alpha": "rad",
                                                 "beta": "rad", "gamma": "rad"}
