"""Joint layouts generated from radii and angles (the file stores the explicit coordinates)."""

from __future__ import annotations

import numpy as np


def circle_points(radius_m: float, angles_deg: np.ndarray, z_m: float = 0.0) -> np.ndarray:
    """Points on a circle of ``radius_m`` at ``angles_deg`` about +z; shape (n, 3), metres."""
    a = np.radians(np.asarray(angles_deg, dtype=float))
    return np.column_stack([radius_m * np.cos(a), radius_m * np.sin(a), np.full(a.shape, z_m)])


def paired_hexapod_joints(
    base_radius_m: float = 0.40,
    platform_radius_m: float = 0.25,
    pair_separation_deg: float = 20.0,
    base_pair_centres_deg: tuple[float, float, float] = (0.0, 120.0, 240.0),
    platform_pair_centres_deg: tuple[float, float, float] = (60.0, 180.0, 300.0),
) -> tuple[np.ndarray, np.ndarray]:
    """Base and platform joints of a 6-6 platform with its joints in pairs; each (6, 3), m.

    Base joints come in order of angle (the pair at 0 deg gives joints at -10 and +10 deg
    for a 20 deg separation). Leg i joins base joint i to the nearest platform joint of the
    *neighbouring* pair (the pair on the side of base joint i away from its partner), which
    gives the usual crossed, non-singular 6-6 arrangement.
    """
    half = pair_separation_deg / 2.0
    base_deg = np.array([c + s for c in base_pair_centres_deg for s in (-half, half)])
    plat_candidates = np.array([c + s for c in platform_pair_centres_deg for s in (-half, half)])
    platform_deg = np.empty(6)
    for i, theta in enumerate(base_deg):
        partner = base_deg[i ^ 1]
        side = np.sign(np.sin(np.radians(theta - partner)))  # +1: partner is clockwise of i
        # Angular distance to each candidate, measured on the far side from the partner.
        gaps = np.mod(side * (plat_candidates - theta), 360.0)
        platform_deg[i] = plat_candidates[np.argmin(gaps)]
    return circle_points(base_radius_m, base_deg), circle_points(platform_radius_m, platform_deg)
