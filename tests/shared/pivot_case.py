"""A machine and pose whose Jacobian needs a pivot search by magnitude.

The default machine with its legs reordered so that old leg 3 comes first, shifted along x
until that leg's direction has no x part: column 0 of J (the legs' x directions) then reads
[~0, -0.63, -0.63, -0.33, -0.33, 0]. Its largest pivot is negative; a search that compares
signed values keeps the (near) zero on the diagonal and the 6x6 inverse is garbage.
"""

from __future__ import annotations

import numpy as np

from shared.config import Config, load_config

LEG_ORDER = [2, 0, 1, 3, 4, 5]


def _toml(rows: np.ndarray) -> str:
    return "[" + ", ".join("[" + ", ".join(repr(float(v)) for v in row) + "]"
                           for row in rows) + "]"


def pivot_case(*overrides: str) -> tuple[Config, np.ndarray]:
    """(config of the reordered machine, the pose (6,) where J[0, 0] ~ 0 < |J[1, 0]|)."""
    g = load_config().geometry
    base, plat = g.base_joints_m[LEG_ORDER], g.platform_joints_m[LEG_ORDER]
    config = load_config(overrides=[
        f"geometry.base_joints_m={_toml(base)}", f"geometry.platform_joints_m={_toml(plat)}",
        "geometry.leg_length_max_m=1.0",        # legs up to 0.72 m at that pose
        *overrides])
    pose = np.array([base[0, 0] - plat[0, 0], 0, 0, 0, 0, 0])
    return config, pose
