"""Check 4: M symmetric positive definite over the workspace; at neutral, at rest, the forces
carry the weight. Also M, V, G against the direct inverse dynamics, and G against the
potential energy by virtual work."""

from __future__ import annotations

import numpy as np

from shared.config import load_config
from shared.dynamics import DynamicsModel
from shared.kinematics import Kinematics
from tests.shared.dynamics.dyn_cases import random_states


def test_mass_matrix_is_symmetric_positive_definite(machine):
    model = DynamicsModel(machine)
    poses, rates, _ = random_states(machine, 500, seed=21, margin_m=0.0)
    for pose, rate in zip(poses, rates):
        m, _, _ = model.mvg(pose, rate)
        assert np.max(np.abs(m - m.T)) <= 1e-12 * np.max(np.abs(m))
        assert np.linalg.eigvalsh(m)[0] > machine.actuator.reflected_inertia_kg * 0.999
        assert np.array_equal(m, model.mvg(pose, np.zeros(6))[0])  # M depends on X only


def test_mvg_matches_the_direct_inverse_dynamics(machine):
    """u is affine in X_ddot: its slope is M J and its value at l_ddot = 0 is V + G."""
    model, kin = DynamicsModel(machine), Kinematics(machine.geometry)
    poses, rates, accs = random_states(machine, 50, seed=9)
    for pose, rate, acc in zip(poses, rates, accs):
        m, v, g = model.mvg(pose, rate)
        jac, jdot = kin.jacobian_and_dot(pose, rate)
        slope = np.column_stack([model.forces(pose, rate, acc + e) - model.forces(pose, rate, acc)
                                 for e in np.eye(6)])
        assert np.allclose(slope, m @ jac, rtol=0, atol=1e-9 * np.max(np.abs(m)))
        acc0 = np.linalg.solve(jac, -jdot @ rate)  # the X_ddot with l_ddot = 0
        assert np.allclose(model.forces(pose, rate, acc0), v + g, rtol=0, atol=1e-9 * 1e3)


def test_gravity_is_the_gradient_of_the_potential_energy(machine):
    """Virtual work: J^T G = dU/dX (central differences of the body-by-body energy)."""
    model, kin = DynamicsModel(machine), Kinematics(machine.geometry)
    poses, _, _ = random_states(machine, 20, seed=4)
    h = 1e-6
    for pose in poses:
        _, _, g = model.mvg(pose, np.zeros(6))
        grad = np.array([(model.energy(pose + h * e, np.zeros(6))[1]
                          - model.energy(pose - h * e, np.zeros(6))[1]) / (2 * h)
                         for e in np.eye(6)])
        assert np.allclose(kin.jacobian(pose).T @ g, grad, rtol=0, atol=1e-6)


def test_neutral_at_rest_massless_legs_carry_the_platform_weight():
    machine = load_config(overrides=[f"leg.{b}.mass_kg=0.0" for b in ("cylinder", "rod")]).machine
    model, kin = DynamicsModel(machine), Kinematics(machine.geometry)
    zero = np.zeros(6)
    u = model.forces(zero, zero, zero)
    _, r, n, _ = kin.legs(zero)
    weight = np.array([0.0, 0.0, machine.platform.mass_kg * machine.world.gravity_mps2])
    assert np.allclose(u @ n, weight, rtol=1e-12)
    assert np.allclose(np.sum(np.cross(r, u[:, None] * n), axis=0),
                       np.cross(machine.platform.com_m, weight), atol=1e-9)
    assert np.allclose(u, model.mvg(zero, zero)[2], rtol=1e-13)


def test_neutral_at_rest_forces_carry_the_weight(machine):
    """Vertical components: the platform and rods, plus each leg's lever share of its own
    bodies, from the virtual work of a vertical shift (dn_z/dz = (1 - n_z^2) / l):

        sum_i u_i n_iz = g [m_p + 6 m_r + sum_i (m_c d_c - m_r d_r)(1 - n_iz^2) / l_i]
    """
    model, kin = DynamicsModel(machine), Kinematics(machine.geometry)
    zero = np.zeros(6)
    u = model.forces(zero, zero, zero)
    _, _, n, l = kin.legs(zero)
    cyl, rod = machine.leg.cylinder, machine.leg.rod
    lever = (cyl.mass_kg * cyl.com_from_base_joint_m - rod.mass_kg * rod.com_from_platform_joint_m)
    expected = machine.world.gravity_mps2 * (machine.platform.mass_kg + 6 * rod.mass_kg
                                             + np.sum(lever * (1 - n[:, 2] ** 2) / l))
    assert np.isclose(u @ n[:, 2], expected, rtol=1e-12)
    total = machine.platform.mass_kg + 6 * (cyl.mass_kg + rod.mass_kg)
    assert machine.platform.mass_kg < (u @ n[:, 2]) / machine.world.gravity_mps2 < total
