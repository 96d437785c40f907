"""The machine's inertias packed for the compiled kernels, and the legs' joint frames.

Everything here is computed once per machine and never changes: the kernels read a flat
float64 parameter vector (indices below) and the frames of the legs' universal joints.
"""

from __future__ import annotations

import numpy as np

from shared.config import Machine
from shared.kinematics import universal_joint_axes

# Indices into the parameter vector (all SI).
MASS_P = 0  # platform + payload mass, kg
COM_P = 1  # 3 entries: COM from O_u, platform frame, m
INERTIA_P = 4  # 9 entries (row-major): inertia about the COM, platform axes, kg m^2
MASS_C = 13  # cylinder mass, kg
DIST_C = 14  # cylinder COM from the base joint along the leg, m
INERTIA_C_T = 15  # cylinder transverse inertia at its COM, kg m^2
INERTIA_C_A = 16  # cylinder axial inertia at its COM, kg m^2
MASS_R = 17  # rod mass, kg
DIST_R = 18  # rod COM from the platform joint along the leg (towards the base), m
INERTIA_R_T = 19
INERTIA_R_A = 20
MASS_A = 21  # m_a of eq. (5): reflected inertia of the rotating parts, kg
DAMPING = 22  # c of eq. (5), N s/m
GRAVITY = 23  # |g| along -z, m/s^2
N_PARAMS = 24


def pack_parameters(machine: Machine) -> np.ndarray:
    """The flat parameter vector (N_PARAMS,) of ``machine``; read-only."""
    p = np.zeros(N_PARAMS)
    plat, cyl, rod, act = machine.platform, machine.leg.cylinder, machine.leg.rod, machine.actuator
    p[MASS_P] = plat.mass_kg
    p[COM_P:COM_P + 3] = plat.com_m
    p[INERTIA_P:INERTIA_P + 9] = np.asarray(plat.inertia_kgm2, dtype=float).reshape(9)
    p[MASS_C] = cyl.mass_kg
    p[DIST_C] = cyl.com_from_base_joint_m
    p[INERTIA_C_T] = cyl.inertia_transverse_kgm2
    p[INERTIA_C_A] = cyl.inertia_axial_kgm2
    p[MASS_R] = rod.mass_kg
    p[DIST_R] = rod.com_from_platform_joint_m
    p[INERTIA_R_T] = rod.inertia_transverse_kgm2
    p[INERTIA_R_A] = rod.inertia_axial_kgm2
    p[MASS_A] = act.reflected_inertia_kg
    p[DAMPING] = act.damping_ns_per_m
    p[GRAVITY] = machine.world.gravity_mps2
    p.setflags(write=False)
    return p


def joint_frames(machine: Machine) -> np.ndarray:
    """Frames of the six universal joints, (6, 3, 3): rows e1, e2, e3 of each leg.

    e1 = a1 (first hinge, fixed in the base), e2 = n0 x a1 (second hinge at neutral),
    e3 = n0 (neutral leg direction); right-handed, e1 x e2 = e3. With the hinge angles
    theta1 about e1 and then theta2 about the carried second axis, the leg direction is
    n = sin(t2) e1 - cos(t2) sin(t1) e2 + cos(t2) cos(t1) e3.
    """
    g = machine.geometry
    top = np.asarray(g.platform_joints_m) + np.array([0.0, 0.0, g.neutral_height_m])
    n0 = top - np.asarray(g.base_joints_m)
    n0 /= np.linalg.norm(n0, axis=1, keepdims=True)
    a1 = universal_joint_axes(g)
    frames = np.empty((6, 3, 3))
    frames[:, 0] = a1
    frames[:, 1] = np.cross(n0, a1)
    frames[:, 2] = n0
    frames.setflags(write=False)
    return frames
