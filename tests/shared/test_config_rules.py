"""The machine description's rules at their edges: the stroke's lower bound, a singular
(only semi-definite) inertia, the FK condition limit's margin, the axisymmetric-inertia rule."""

from __future__ import annotations

import numpy as np
import pytest

from shared.config import load_config
from shared.errors import ConfigError
from shared.kinematics import Kinematics


def problems(*overrides: str):
    with pytest.raises(ConfigError) as info:
        load_config(None, list(overrides))
    return info.value.problems


def neutral_length_m() -> float:
    lengths = Kinematics(load_config().geometry).leg_lengths(np.zeros(6))
    assert np.ptp(lengths) < 1e-15          # the default machine: all six alike
    return float(lengths[0])


@pytest.mark.parametrize("above", [0.0, 1e-4])      # at the neutral length, and above it
def test_neutral_legs_must_be_strictly_above_the_stroke_minimum(above):
    lo = neutral_length_m() + above
    (problem,) = problems(f"geometry.leg_length_min_m={lo!r}")
    assert problem.key == "geometry.neutral_height_m"
    assert "leg 1 0.609747 m" in problem.found and "strictly between" in problem.expected


def test_a_stroke_minimum_just_below_the_neutral_legs_is_accepted():
    lo = neutral_length_m() - 1e-6
    assert load_config(None, [f"geometry.leg_length_min_m={lo!r}"]).geometry.leg_length_min_m \
        == lo


@pytest.mark.parametrize("key", ["hal.sim.power_up_offset", "hal.homing.reference_pose"])
def test_a_pose_below_the_stroke_is_refused(key):
    """z = -0.12 m puts every leg at 0.504 m, below the 0.51 m minimum (z = -0.10 m: 0.521 m)."""
    (problem,) = problems(f"{key}=[0, 0, -0.12, 0, 0, 0]")
    assert problem.key == key and "leg 1 0.5042 m" in problem.found
    assert "0.51..0.71 m" in problem.expected
    section, name = key.removeprefix("hal.").split(".")
    accepted = load_config(None, [f"{key}=[0, 0, -0.10, 0, 0, 0]"])
    assert getattr(getattr(accepted.hal, section), name)[2] == -0.10
    assert accepted.hal.sim_power_up_pose[2] == -0.10


@pytest.mark.parametrize("key", ["platform.inertia_kgm2", "plant.platform.inertia_kgm2"])
@pytest.mark.parametrize("inertia", [
    "[[1, 0, 0], [0, 1, 0], [0, 0, 0]]",        # a rod: one principal moment zero
    "[[1, 1, 0], [1, 1, 0], [0, 0, 2]]",        # eigenvalues 0, 2, 2: semi-definite, not diagonal
])
def test_a_singular_inertia_is_refused(key, inertia):
    (problem,) = problems(f"{key}={inertia}")
    assert problem.key == key
    assert "eigenvalues" in problem.found and "positive definite" in problem.expected


def test_the_condition_limit_may_be_exactly_twice_the_neutral_condition():
    neutral = Kinematics(load_config().geometry).condition(np.zeros(6))
    assert neutral == pytest.approx(26.638, abs=1e-3)
    at = load_config(None, [f"kinematics.fk_condition_limit={2 * neutral!r}"])
    assert at.kinematics.fk_condition_limit == 2 * neutral
    below = float(np.nextafter(2 * neutral, 0.0))
    for limit in (below, 2 * neutral * (1 - 1e-6), 1.5 * neutral):
        (problem,) = problems(f"kinematics.fk_condition_limit={limit!r}")
        assert problem.key == "kinematics.fk_condition_limit"
        assert "2 x the neutral pose's condition 26.6" in problem.expected


@pytest.mark.parametrize("body", ["cylinder", "rod"])
def test_axisymmetric_inertia_may_have_axial_up_to_twice_transverse(body):
    transverse = 0.0125
    ok = load_config(None, [f"leg.{body}.inertia_transverse_kgm2={transverse}",
                            f"leg.{body}.inertia_axial_kgm2={2 * transverse}"])
    assert getattr(ok.leg, body).inertia_axial_kgm2 == 2 * transverse     # a thin disc
    (problem,) = problems(f"leg.{body}.inertia_transverse_kgm2={transverse}",
                          f"leg.{body}.inertia_axial_kgm2={2 * transverse * (1 + 1e-6)!r}")
    assert problem.key == f"leg.{body}" and "2 x transverse >= axial" in problem.expected
