"""Check 3: power balance, d/dt (kinetic + potential) = sum(u l_dot) - c sum(l_dot^2).

dE/dt by a five-point central difference of the model's body-by-body energy (itself checked
against MuJoCo's) with h = 1e-4 s: truncation error O(h^4), far below the tolerance
|dE/dt - P| <= 1e-6 max(1 W, max |sum u l_dot|) along the whole trajectory.
"""

from __future__ import annotations

import numpy as np
import pytest

from pc_host.trajectory import load_trajectory
from shared.dynamics import DynamicsModel
from shared.kinematics import Kinematics

H_S = 1e-4
TRAJECTORIES = {
    "paper": np.arange(0.2 + 3 * H_S, 12.0 - 3 * H_S, 0.05),
    "ptp:x=20mm,y=-15mm,z=25mm,alpha=5deg,beta=-3deg,gamma=4deg,T=0.8": np.linspace(0.0, 0.8,
                                                                                   161),
}


def _energy(model, traj, t):
    s = traj.sample(np.atleast_1d(t))
    return sum(model.energy(s.pose[0], s.pose_rate[0]))


def power_residual(machine, spec, times):
    model, kin = DynamicsModel(machine), Kinematics(machine.geometry)
    traj = load_trajectory(spec)
    s = traj.sample(times)
    u = model.forces(s.pose, s.pose_rate, s.pose_acc)
    _, ld, _ = kin.leg_motion(s.pose, s.pose_rate, s.pose_acc)
    power_in = np.sum(u * ld, axis=1)
    loss = machine.actuator.damping_ns_per_m * np.sum(ld * ld, axis=1)
    de_dt = np.array([(_energy(model, traj, t - 2 * H_S) - 8 * _energy(model, traj, t - H_S)
                       + 8 * _energy(model, traj, t + H_S) - _energy(model, traj, t + 2 * H_S))
                      / (12 * H_S) for t in times])
    return de_dt - (power_in - loss), max(1.0, float(np.max(np.abs(power_in))))


@pytest.mark.parametrize("spec", sorted(TRAJECTORIES))
def test_power_balance(machine, spec):
    residual, scale = power_residual(machine, spec, TRAJECTORIES[spec])
    assert np.max(np.abs(residual)) <= 1e-6 * scale, np.max(np.abs(residual)) / scale


def test_power_balance_can_fail(default_machine):
    """Dropping the damping loss from the balance breaks it (the test sees c l_dot)."""
    spec = "paper"
    residual, scale = power_residual(default_machine, spec, TRAJECTORIES[spec][::10])
    kin = Kinematics(default_machine.geometry)
    s = load_trajectory(spec).sample(TRAJECTORIES[spec][::10])
    _, ld, _ = kin.leg_motion(s.pose, s.pose_rate, s.pose_acc)
    loss = default_machine.actuator.damping_ns_per_m * np.sum(ld * ld, axis=1)
    assert np.max(np.abs(residual - loss)) > 1e-3 * scale
