"""The machine's inertias packed for the compiled kernels.

Computed once per machine and never changed: the kernels read a flat float64 parameter
vector (indices below) and the frames of the legs' universal joints
(``shared.kinematics.universal_joint_frames``).
"""

from __future__ import annotations

import numpy as np

from shared.config import Machine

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

