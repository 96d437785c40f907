"""Load every kinematics kernel and run it once, before a process reports ready."""

from __future__ import annotations

import numpy as np

from shared.config import Geometry, KinematicsSettings
from shared.kinematics import kernels as k
from shared.kinematics._tuples import (
    fk_settings_of,
    kin_work_buffer,
    kin_work_of,
    leg_geometry_of,
)


def warm_up() -> None:
    """Run each compiled entry point once on the default geometry (well under 1 ms cached).

    The first call compiles or loads each (``shared.numba_cache.entry``); the run also
    touches their code and data pages. For ``spm warm-up`` and tests: a real-time process
    loads only the entry points it calls (pc_host.run._warm). Idempotent.
    """
    geo = tuple(leg_geometry_of(Geometry()))
    fk = tuple(fk_settings_of(KinematicsSettings()))
    buf = kin_work_buffer()
    wk = kin_work_of(buf)
    pose, rate, l, ld, ldd = (np.zeros(6) for _ in range(5))
    poses = np.zeros((1, 6))
    rot, r, n = np.zeros((3, 3)), np.zeros((6, 3)), np.zeros((6, 3))
    k.rotation_into(0.0, 0.0, 0.0, rot)
    k.rotation_into(0.0, 0.0, 0.0, wk.rot)
    k.euler_rate_into(0.0, 0.0, rot)
    k.euler_rate_into(0.0, 0.0, wk.e)
    k.call_legs(pose, geo, rot, r, n, l)
    k.call_leg_motion(pose, rate, rate, geo, buf, l, ld, ldd)
    k.call_leg_motion_batch(poses, poses, poses, geo, buf, poses.copy(), poses.copy(),
                            poses.copy())
    k.call_lengths_batch(poses, geo, buf, poses.copy())
    diag, last = np.zeros(3), np.zeros(6)
    k.call_forward(l, last, geo, fk, buf, pose, diag)
    k.call_forward_warm(l, last, geo, fk, buf, pose, diag)
