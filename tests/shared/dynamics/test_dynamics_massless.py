"""Check 2: with massless legs the forces are J^-T times the platform's Newton-Euler wrench."""

from __future__ import annotations

import numpy as np
import pytest

from shared.config import load_config
from shared.dynamics import DynamicsModel
from shared.kinematics import Kinematics
from tests.shared.dynamics.dyn_cases import MACHINES, paper_states, random_states
from tests.shared.dynamics.mujoco_reference import rotation_and_rates

MASSLESS = [f"leg.{body}.{key}=0.0" for body in ("cylinder", "rod")
            for key in ("mass_kg", "inertia_axial_kgm2", "inertia_transverse_kgm2")]
NO_ACTUATOR = ["actuator.reflected_inertia_kg=0.0", "actuator.damping_ns_per_m=0.0"]


def newton_euler_forces(machine, pose, rate, acc):
    """u = J_t^-T [F; tau_O] of the platform alone, written out independently."""
    p = machine.platform
    rot, omega, omega_dot = rotation_and_rates(pose, rate, acc)
    rho = rot @ p.com_m
    a_com = acc[:3] + np.cross(omega_dot, rho) + np.cross(omega, np.cross(omega, rho))
    force = p.mass_kg * (a_com - np.array([0.0, 0.0, -machine.world.gravity_mps2]))
    inertia = rot @ p.inertia_kgm2 @ rot.T
    torque = inertia @ omega_dot + np.cross(omega, inertia @ omega) + np.cross(rho, force)
    jt = Kinematics(machine.geometry).twist_jacobian(pose)
    return np.linalg.solve(jt.T, np.concatenate([force, torque]))


@pytest.mark.parametrize("name", sorted(MACHINES))
@pytest.mark.parametrize("actuator", [False, True], ids=["no-actuator", "with-actuator"])
def test_massless_legs_give_the_platform_wrench(name, actuator):
    extra = [] if actuator else NO_ACTUATOR
    machine = load_config(overrides=MACHINES[name] + MASSLESS + extra).machine
    model, kin = DynamicsModel(machine), Kinematics(machine.geometry)
    ma, c = machine.actuator.reflected_inertia_kg, machine.actuator.damping_ns_per_m
    _, pp, pr, pa = paper_states(rate_hz=20.0)
    rp, rr, ra = random_states(machine, 200, seed=7)
    for pose, rate, acc in zip(np.vstack([pp, rp]), np.vstack([pr, rr]), np.vstack([pa, ra])):
        expected = newton_euler_forces(machine, pose, rate, acc)
        _, ld, ldd = kin.leg_motion(pose, rate, acc)
        expected = expected + ma * ldd + c * ld
        u = model.forces(pose, rate, acc)
        assert np.max(np.abs(u - expected)) <= 1e-9 * max(1.0, np.max(np.abs(expected)))


def test_legs_with_mass_differ_from_the_platform_wrench(default_machine):
    """The comparison above can fail: the default legs' mass changes the forces."""
    model = DynamicsModel(load_config(overrides=NO_ACTUATOR).machine)
    pose, rate, acc = (x[0] for x in random_states(default_machine, 1, seed=1))
    diff = model.forces(pose, rate, acc) - newton_euler_forces(default_machine, pose, rate, acc)
    assert np.max(np.abs(diff)) > 1.0
