"""Hypothesis strategies of the workspace the kinematics tests sample."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

DEG = np.pi / 180.0
# +-40 mm, +-10 deg: within the default stroke.
LIMITS = np.array([0.04, 0.04, 0.04, 10 * DEG, 10 * DEG, 10 * DEG])
poses = st.lists(st.floats(-1.0, 1.0), min_size=6, max_size=6).map(
    lambda u: np.array(u) * LIMITS)
# Pose rates up to 0.3 m/s and 1 rad/s.
rates = st.lists(st.floats(-1.0, 1.0), min_size=6, max_size=6).map(
    lambda u: np.array(u) * np.array([0.3, 0.3, 0.3, 1.0, 1.0, 1.0]))
