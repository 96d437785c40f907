"""Machines and states shared by the dynamics tests: the default machine and a deliberately
asymmetric one, random states across the workspace and the paper's trajectory."""

from __future__ import annotations

import numpy as np

from pc_host.trajectory import load_trajectory
from shared.config import load_config
from shared.kinematics import Kinematics


def _toml(a) -> str:
    a = np.asarray(a, dtype=float)
    if a.ndim == 1:
        return "[" + ", ".join(repr(float(x)) for x in a) + "]"
    return "[" + ", ".join(_toml(row) for row in a) + "]"


def asymmetric_overrides() -> list[str]:
    """Joints moved off their circles, an off-centre COM, a full inertia, other leg bodies."""
    base = load_config().geometry
    rng = np.random.default_rng(20260101)
    b = np.asarray(base.base_joints_m) + rng.uniform(-0.03, 0.03, (6, 3)) * [1, 1, 0.3]
    p = np.asarray(base.platform_joints_m) + rng.uniform(-0.025, 0.025, (6, 3)) * [1, 1, 0.3]
    inertia = [[2.10, 0.12, -0.08], [0.12, 1.70, 0.05], [-0.08, 0.05, 2.30]]
    return [
        f"geometry.base_joints_m={_toml(b)}", f"geometry.platform_joints_m={_toml(p)}",
        "geometry.neutral_height_m=0.56",
        "platform.mass_kg=71.5", "platform.com_m=[0.015, -0.021, 0.108]",
        f"platform.inertia_kgm2={_toml(inertia)}",
        "leg.cylinder.mass_kg=4.2", "leg.cylinder.com_from_base_joint_m=0.11",
        "leg.cylinder.inertia_axial_kgm2=0.0031", "leg.cylinder.inertia_transverse_kgm2=0.0314",
        "leg.rod.mass_kg=1.1", "leg.rod.com_from_platform_joint_m=0.19",
        "leg.rod.inertia_axial_kgm2=0.00022", "leg.rod.inertia_transverse_kgm2=0.0093",
        "actuator.reflected_inertia_kg=2.7", "actuator.damping_ns_per_m=130",
        "world.gravity_mps2=9.81",
    ]


MACHINES = {"default": [], "asymmetric": asymmetric_overrides()}


def random_states(machine, n: int, seed: int, margin_m: float = 0.005):
    """n random (pose, rate, acc) with every leg inside its stroke (by ``margin_m``).

    Poses: x, y, z within +-60 mm, angles within +-10 deg; rates up to 0.4 m/s and 1.5 rad/s;
    accelerations up to 8 m/s^2 and 30 rad/s^2.
    """
    kin = Kinematics(machine.geometry)
    g = machine.geometry
    rng = np.random.default_rng(seed)
    scale_p = np.array([0.06, 0.06, 0.06, *np.radians([10, 10, 10])])
    poses = []
    for _ in range(200):  # bounded rejection sampling
        cand = rng.uniform(-1, 1, (4 * n, 6)) * scale_p
        l = kin.leg_lengths(cand)
        ok = np.all((l > g.leg_length_min_m + margin_m) & (l < g.leg_length_max_m - margin_m),
                    axis=1)
        poses.extend(cand[ok])
        if len(poses) >= n:
            break
    assert len(poses) >= n, "could not sample enough poses inside the stroke"
    poses = np.array(poses[:n])
    rates = rng.uniform(-1, 1, (n, 6)) * [0.4, 0.4, 0.4, 1.5, 1.5, 1.5]
    accs = rng.uniform(-1, 1, (n, 6)) * [8, 8, 8, 30, 30, 30]
    return poses, rates, accs


def paper_states(rate_hz: float = 100.0):
    """The paper's eq. (10) inside its window [0.2, 12] s: (t, pose, rate, acc)."""
    count = int(round((12.0 - 0.2) * rate_hz))
    t = np.minimum(0.2 + np.arange(count + 1) / rate_hz, 12.0)
    s = load_trajectory("paper").sample(t)
    return s.t_s, s.pose, s.pose_rate, s.pose_acc
