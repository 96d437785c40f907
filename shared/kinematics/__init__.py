"""Kinematics of the 6-6 platform: closed-form IK, Jacobians, Newton-Raphson FK.

Pose X = [x, y, z, alpha, beta, gamma] of O_u relative to neutral (m, rad), R = Rz(gamma)
Ry(beta) Rx(alpha); base frame at the centre of the base joints' plane, z up. The rotation,
the Euler-rate map and the universal-joint frames are ``shared.geometry``'s (re-exported here).
"""

from shared.geometry import euler_rate_matrix, rotation_matrix, universal_joint_frames
from shared.kinematics._forward import FkResult, FkStatus, ForwardKinematics
from shared.kinematics._model import Kinematics

__all__ = ["FkResult", "FkStatus", "ForwardKinematics", "Kinematics", "euler_rate_matrix",
           "rotation_matrix", "universal_joint_frames"]
