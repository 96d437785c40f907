"""Kinematics of the 6-6 platform: closed-form IK, Jacobians, Newton-Raphson FK.

Pose X = [x, y, z, alpha, beta, gamma] of O_u relative to neutral (m, rad), R = Rz(gamma)
Ry(beta) Rx(alpha); base frame at the centre of the base joints' plane, z up. The rotation,
the Euler-rate map and the universal-joint frames are ``shared.geometry``'s (re-exported here).

Each compiled entry point is compiled (or loaded from numba's cache) for its one signature
at its first call (``shared.numba_cache.entry``); ``warm_up()`` loads and runs every one, for
``spm warm-up`` and the tests (a real-time process loads only the ones it calls:
pc_host.run._warm). The kernels take the model tuples ``LegGeometry`` / ``FkSettings`` and
a ``KinWork`` (views of one flat work buffer); see ``_tuples`` for how they cross from Python.
"""

from shared.geometry import euler_rate_matrix, rotation_matrix, universal_joint_frames
from shared.kinematics._forward import FkResult, FkStatus, ForwardKinematics
from shared.kinematics._model import Kinematics
from shared.kinematics._tuples import (
    KIN_WORK_SHAPES,
    KIN_WORK_SIZE,
    FkSettings,
    KinWork,
    LegGeometry,
    buffer_layout,
    buffer_views,
    fk_settings_of,
    kin_work_buffer,
    kin_work_of,
    leg_geometry,
    leg_geometry_of,
    split_buffer,
)
from shared.kinematics._warm import warm_up

__all__ = ["KIN_WORK_SHAPES", "KIN_WORK_SIZE", "FkResult", "FkSettings", "FkStatus",
           "ForwardKinematics", "KinWork", "Kinematics", "LegGeometry", "buffer_layout",
           "buffer_views", "euler_rate_matrix", "split_buffer", "fk_settings_of", "kin_work_buffer",
           "kin_work_of", "leg_geometry", "leg_geometry_of", "rotation_matrix",
           "universal_joint_frames", "warm_up"]
