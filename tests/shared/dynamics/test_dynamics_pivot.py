"""M, V, G where the twist Jacobian's largest pivot is negative (see tests/shared/pivot_case):
the same machine with its legs renumbered gives the same matrices, renumbered."""

from __future__ import annotations

import numpy as np

from shared.config import load_config
from shared.dynamics import DynamicsModel
from tests.shared.pivot_case import LEG_ORDER, pivot_case


def test_mvg_are_the_renumbered_ones_where_the_largest_pivot_is_negative():
    config, pose = pivot_case()
    rate = np.array([0.05, -0.02, 0.03, 0.1, -0.05, 0.2])
    m, v, g = DynamicsModel(config.machine).mvg(pose, rate)
    same_legs = load_config(overrides=["geometry.leg_length_max_m=1.0"])
    m0, v0, g0 = DynamicsModel(same_legs.machine).mvg(pose, rate)
    p = np.eye(6)[LEG_ORDER]
    # Measured: relative agreement 7e-17 (M), 2e-16 (V), 0 (G); a wrong pivot moves M by ~700.
    assert np.abs(m - p @ m0 @ p.T).max() < 1e-10 * np.abs(m0).max()
    assert np.abs(v - p @ v0).max() < 1e-10 * np.abs(v0).max()
    assert np.abs(g - p @ g0).max() < 1e-10 * np.abs(g0).max()
