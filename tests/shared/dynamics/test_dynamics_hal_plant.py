"""Cross-check against the simulated board's plant model (hal/sim/mujoco_model.py).

The plant is built by another module from the same Machine; the same closed-chain solve as in
test_dynamics_mujoco.py runs on it, with the plant's own consistent joint state (its hinge
rates are taken as given and checked for loop closure). Agreement bound as there:
max_j |f_model - f_plant| <= 1e-11 max(1 N, max_j |f_plant|) (measured worst 3.3e-15). The
main check (test_dynamics_mujoco.py) uses an MJCF written independently in
mujoco_reference.py; this one ties the model to the plant that the simulated board runs.
"""

from __future__ import annotations

import mujoco
import numpy as np

from hal.sim.mujoco_model import build_platform_model
from shared.dynamics import DynamicsModel
from tests.shared.dynamics.dyn_cases import paper_states, random_states
from tests.shared.dynamics.mujoco_reference import (
    ChainLayout,
    closed_chain_forces,
    rotation_and_rates,
)


def _plant(machine):
    pm = build_platform_model(machine, timestep_s=0.001, end_stops=False)
    layout = ChainLayout(
        free_qpos=pm.free_qpos, free_dof=pm.free_dof,
        slide_qpos=np.asarray(pm.slide_qpos), slide_dof=np.asarray(pm.slide_dof),
        tips=tuple((a.rod_body, np.zeros(3)) for a in pm.legs),
        joints=tuple((pm.platform_body, np.array(machine.geometry.platform_joints_m[i]))
                     for i in range(6)))
    return pm, layout


def test_agrees_with_the_plant_model(machine):
    pm, layout = _plant(machine)
    data = mujoco.MjData(pm.model)
    model = DynamicsModel(machine)
    _, pp, pr, pa = paper_states(rate_hz=10.0)
    rp, rr, ra = random_states(machine, 100, seed=17)
    worst = 0.0
    for pose, rate, acc in zip(np.vstack([pp, rp]), np.vstack([pr, rr]), np.vstack([pa, ra])):
        qpos, qvel = pm.consistent_state(pose, rate)
        rot, _, omega_dot = rotation_and_rates(pose, rate, acc)
        sol = closed_chain_forces(pm.model, data, layout, qpos, qvel, acc[:3],
                                  rot.T @ omega_dot, solve_rates=False)
        assert sol.position_residual_m < 1e-12 and sol.given_velocity_residual < 1e-12
        assert sol.acceleration_residual < 1e-9
        f = sol.forces_n
        err = np.max(np.abs(model.forces(pose, rate, acc) - f)) / max(1.0, np.max(np.abs(f)))
        assert err <= 1e-11          # measured worst 3.3e-15; a tan -> sin slip: 2e-8..3e-7
        worst = max(worst, err)
    print(f"plant model: worst relative force error {worst:.2e}")
