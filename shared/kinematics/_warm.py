"""Load every kinematics kernel and run it once, before a process reports ready."""

from __future__ import annotations

import numpy as np

from shared.config import Geometry, KinematicsSettings
from shared.kinematics import kernels as k
from shared.kinematics._tuples import fk_settings_of, kin_work, leg_geometry_of


def warm_up() -> None:
    """Run each compiled entry point once on the default geometry (about 1 ms when cached).

    The eager signatures compiled or loaded them at import; the run also touches their code
    and data pages, so the first cycle of a real-time loop pays for neither. Idempotent.
    """
    geo = leg_geometry_of(Geometry())
    fk = fk_settings_of(KinematicsSettings())
    wk = kin_work()
    pose, rate, l, ld, ldd = (np.zeros(6) for _ in range(5))
    poses = np.zeros((1, 6))
    k.rotation_into(0.0, 0.0, 0.0, wk.rot)
    k.euler_rate_into(0.0, 0.0, wk.e)
    k.legs_into(pose, geo, wk.rot, wk.r, wk.n, l)
    k.leg_motion_into(pose, rate, rate, geo, wk, l, ld, ldd)
    k.leg_motion_batch(poses, poses, poses, geo, wk, poses.copy(), poses.copy(), poses.copy())
    k.lengths_batch(poses, geo, wk, poses.copy())
    diag, last = np.zeros(3), np.zeros(6)
    k.forward_into(l, last, geo, fk, wk, pose, diag)
    k.forward_warm_into(l, last, geo, fk, wk, pose, diag)
