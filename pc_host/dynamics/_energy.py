"""Kinetic and potential energy of the machine, body by body (numpy; for checks, not the hot path).

The cylinder's angular velocity is taken here from the universal joint's hinge angles and
their rates, a different route from the kernels' (n x n_dot + s n): with n1, n2, n3 the
leg direction in the joint frame (e1, e2, e3),

    theta2 = asin(n1),  theta1 = atan2(-n2, n3)
    theta2_d = n1_d / cos(theta2),  theta1_d = (n2 n3_d - n3 n2_d) / (n2^2 + n3^2)
    omega_c = theta1_d e1 + theta2_d a2,   a2 = cos(theta1) e2 + sin(theta1) e3.
"""

from __future__ import annotations

import numpy as np

from shared.config import Machine
from shared.kinematics import Kinematics, euler_rate_matrix


def energy(machine: Machine, frames: np.ndarray, pose: np.ndarray,
           pose_rate: np.ndarray) -> tuple[float, float]:
    """(kinetic, potential), J, at one state; ``frames`` (6,3,3): universal_joint_frames."""
    g = machine.world.gravity_mps2
    plat, cyl, rod = machine.platform, machine.leg.cylinder, machine.leg.rod
    kin = Kinematics(machine.geometry)
    rot, r, n, l = kin.legs(pose)
    v = pose_rate[:3]
    omega = euler_rate_matrix(pose[4], pose[5]) @ pose_rate[3:]
    t = np.array([pose[0], pose[1], machine.geometry.neutral_height_m + pose[2]])

    rho = rot @ plat.com_m
    v_com = v + np.cross(omega, rho)
    inertia_w = rot @ plat.inertia_kgm2 @ rot.T
    kinetic = 0.5 * plat.mass_kg * v_com @ v_com + 0.5 * omega @ inertia_w @ omega
    potential = plat.mass_kg * g * (t + rho)[2]

    base = np.asarray(machine.geometry.base_joints_m)
    ld = np.einsum("ij,ij->i", n, v + np.cross(omega, r))
    for i in range(6):
        e1, e2, e3 = frames[i]
        v_p = v + np.cross(omega, r[i])
        n_dot = (v_p - n[i] * ld[i]) / l[i]
        n1, n2, n3 = n[i] @ e1, n[i] @ e2, n[i] @ e3
        n1d, n2d, n3d = n_dot @ e1, n_dot @ e2, n_dot @ e3
        th1 = np.arctan2(-n2, n3)
        th2 = np.arcsin(n1)
        th1d = (n2 * n3d - n3 * n2d) / (n2 * n2 + n3 * n3)
        th2d = n1d / np.cos(th2)
        a2 = np.cos(th1) * e2 + np.sin(th1) * e3
        omega_c = th1d * e1 + th2d * a2
        w_axial = omega_c @ n[i]
        w_perp2 = omega_c @ omega_c - w_axial ** 2
        for body, dist, from_top in ((cyl, cyl.com_from_base_joint_m, False),
                                     (rod, rod.com_from_platform_joint_m, True)):
            if from_top:
                pos = base[i] + (l[i] - dist) * n[i]
                vel = v_p - dist * n_dot
            else:
                pos = base[i] + dist * n[i]
                vel = dist * n_dot
            kinetic += 0.5 * body.mass_kg * vel @ vel
            kinetic += 0.5 * (body.inertia_transverse_kgm2 * w_perp2
                              + body.inertia_axial_kgm2 * w_axial ** 2)
            potential += body.mass_kg * g * pos[2]
    kinetic += 0.5 * machine.actuator.reflected_inertia_kg * ld @ ld
    return float(kinetic), float(potential)
