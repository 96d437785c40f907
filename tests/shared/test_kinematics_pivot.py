"""The FK's 6x6 inverse pivots on the largest magnitude, also when that entry is negative."""

from __future__ import annotations

import numpy as np

from shared.kinematics import FkStatus, ForwardKinematics, Kinematics
from tests.shared.pivot_case import pivot_case


def test_the_case_has_a_negative_largest_pivot_and_a_zero_diagonal():
    config, pose = pivot_case()
    column = Kinematics(config.geometry).jacobian(pose)[:, 0]
    assert abs(column[0]) < 1e-15 and column.min() < -0.6 and column.max() < 1e-15


def test_one_newton_step_is_exact_where_the_largest_pivot_is_negative():
    """One iteration from the special pose towards a pose 1 mm higher equals the step
    numpy's LU solve takes (measured agreement 4e-19 m; asserted to 1e-14 m)."""
    config, pose = pivot_case("kinematics.fk_max_iterations=1")
    kin = Kinematics(config.geometry)
    target = kin.leg_lengths(pose + [0, 0, 1e-3, 0, 0, 0])
    lengths = kin.leg_lengths(pose)
    expected = pose - np.linalg.solve(kin.jacobian(pose),
                                      (lengths**2 - target**2) / (2 * lengths))
    result = ForwardKinematics(config.geometry, config.kinematics).solve_from(target, pose)
    assert result.status is FkStatus.ITERATION_LIMIT and result.iterations == 1
    assert np.abs(result.pose - expected).max() < 1e-14


def test_fk_converges_quadratically_from_there():
    config, pose = pivot_case()
    kin = Kinematics(config.geometry)
    goal = pose + [0, 0, 1e-3, 0, 0, 0]
    result = ForwardKinematics(config.geometry, config.kinematics).solve_from(
        kin.leg_lengths(goal), pose)
    assert result.ok and result.iterations == 2          # a wrong first step needs 4
    assert np.abs(result.pose - goal).max() < 1e-11
