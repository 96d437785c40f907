"""Check 1: the model's actuator forces against MuJoCo's closed-chain inverse dynamics.

Agreement measure, per state:
max_j |f_model,j - f_mujoco,j| <= 1e-11 * max(1 N, max_j |f_mujoco,j|).
Both the direct u(X, X_dot, X_ddot) and M l_ddot + V + G (with MuJoCo's own l_ddot) are checked.
"""

from __future__ import annotations

import numpy as np
import pytest

from shared.dynamics import DynamicsModel
from tests.shared.dynamics.dyn_cases import paper_states, random_states
from tests.shared.dynamics.mujoco_reference import MujocoReference

# Measured worst: 5.0e-14 along the paper trajectory, 5.5e-15 at random states (both machines);
# 1e-11 leaves a margin of 200; a tan -> sin slip in the joint terms gives 2e-8..3e-7.
REL_TOL = 1e-11


@pytest.fixture(scope="module")
def pair(machine):
    return DynamicsModel(machine), MujocoReference(machine)


def _check_states(pair, poses, rates, accs):
    model, ref = pair
    worst = 0.0
    for pose, rate, acc in zip(poses, rates, accs):
        sol = ref.solve(pose, rate, acc)
        # The joint state must satisfy every loop closure, else the comparison means nothing.
        assert sol.position_residual_m < 1e-12
        assert sol.efc_residual_m < 1e-12
        assert sol.velocity_residual < 1e-12
        assert sol.acceleration_residual < 1e-9
        f_ref = sol.forces_n
        scale = max(1.0, float(np.max(np.abs(f_ref))))
        u = model.forces(pose, rate, acc)
        m, v, g = model.mvg(pose, rate)
        u_mvg = m @ sol.slide[2] + v + g
        err = max(np.max(np.abs(u - f_ref)), np.max(np.abs(u_mvg - f_ref))) / scale
        assert err <= REL_TOL, (pose, rate, acc, u, f_ref)
        worst = max(worst, err)
    return worst


def test_reference_state_matches_the_kinematics(pair):
    """MuJoCo's slide positions, rates and accelerations are the legs' l, l_dot, l_ddot."""
    from shared.kinematics import Kinematics

    model, ref = pair
    kin = Kinematics(model.machine.geometry)
    poses, rates, accs = random_states(model.machine, 20, seed=5)
    for pose, rate, acc in zip(poses, rates, accs):
        sol = ref.solve(pose, rate, acc)
        expected = np.stack(kin.leg_motion(pose, rate, acc))
        assert np.allclose(sol.slide, expected, rtol=0, atol=1e-9 * (1 + np.abs(expected)))


def test_agrees_with_mujoco_along_the_paper_trajectory(pair):
    _, poses, rates, accs = paper_states(rate_hz=50.0)
    worst = _check_states(pair, poses, rates, accs)
    print(f"paper trajectory: worst relative force error {worst:.2e}")


def test_agrees_with_mujoco_at_random_states(pair):
    poses, rates, accs = random_states(pair[0].machine, 300, seed=11)
    worst = _check_states(pair, poses, rates, accs)
    print(f"random states: worst relative force error {worst:.2e}")


def test_energy_agrees_with_mujoco(pair):
    """The model's body-by-body energy (used by the power balance) is MuJoCo's too."""
    model, ref = pair
    poses, rates, accs = random_states(model.machine, 50, seed=3)
    for pose, rate, acc in zip(poses, rates, accs):
        kinetic, potential = model.energy(pose, rate)
        k_ref, p_ref = ref.solve(pose, rate, acc).energy_j
        assert abs(kinetic - k_ref) <= 1e-9 * max(1.0, k_ref)
        assert abs(potential - p_ref) <= 1e-9 * max(1.0, abs(p_ref))


def test_the_comparison_can_fail(default_machine):
    """A model of a slightly different machine (2 % rod mass) is caught by the same bound."""
    import dataclasses

    leg = default_machine.leg
    other = dataclasses.replace(
        default_machine,
        leg=dataclasses.replace(leg, rod=dataclasses.replace(leg.rod,
                                                             mass_kg=leg.rod.mass_kg * 1.02)))
    model, ref = DynamicsModel(other), MujocoReference(default_machine)
    poses, rates, accs = random_states(default_machine, 5, seed=2)
    errs = []
    for pose, rate, acc in zip(poses, rates, accs):
        f_ref = ref.solve(pose, rate, acc).forces_n
        errs.append(np.max(np.abs(model.forces(pose, rate, acc) - f_ref))
                    / max(1.0, np.max(np.abs(f_ref))))
    assert min(errs) > 100 * REL_TOL
