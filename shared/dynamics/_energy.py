"""Kinetic and potential energy of the machine, body by body (numpy; for checks, not the hot path).

The cylinder's angular velocity is taken here from the universal joint's hinge angles and
their rates (``shared.geometry.universal_joint_angles``), a different route from the
kernels' (n x n_dot + s n): with n1, n2, n3 the leg direction in the joint frame (e1, e2, e3),

    theta2 = asin(n1),  theta1 = atan2(-n2, n3)
    theta2_d = n1_d / cos(theta2),  theta1_d = (n2 n3_d - n3 n2_d) / (n2^2 + n3^2)
    omega_c = theta1_d e1 + theta2_d a2,   a2 = cos(theta1) e2 + sin(theta1) e3.
"""

from __future__ import annotations

import numpy as np

from shared import geometry
from shared.config import Machine


def energy(machine: Machine, frames: np.ndarray, pose: np.ndarray,
           pose_rate: np.ndarray) -> tuple[float, float]:
    """(kinetic, potential), J, at one state; ``frames`` (6,3,3): universal_joint_frames."""
    g = machine.world.gravity_mps2
    plat, cyl, rod = machine.platform, machine.leg.cylinder, machine.leg.rod
    leg = geometry.legs(machine.geometry, pose)
    rot, n, l = leg.rotation, leg.directions, leg.lengths_m
    twist = geometry.platform_twist(pose, pose_rate)
    v, omega = twist[:3], twist[3:]
    move = geometry.leg_velocities(leg, twist)
    ld = move.rates_mps
    th1, _, th1d, th2d = geometry.universal_joint_angles(frames, n, move.direction_rates)
    t = leg.position_m

    rho = rot @ plat.com_m
    v_com = v + np.cross(omega, rho)
    inertia_w = rot @ plat.inertia_kgm2 @ rot.T
    kinetic = 0.5 * plat.mass_kg * v_com @ v_com + 0.5 * omega @ inertia_w @ omega
    potential = plat.mass_kg * g * (t + rho)[2]

    base = np.asarray(machine.geometry.base_joints_m)
    for i in range(6):
        e1, e2, e3 = frames[i]
        v_p, n_dot = move.joint_velocities_mps[i], move.direction_rates[i]
        a2 = np.cos(th1[i]) * e2 + np.sin(th1[i]) * e3
        omega_c = th1d[i] * e1 + th2d[i] * a2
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
