"""The MuJoCo plant: the model builder, loop closure, holding at neutral, open-loop motion."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from hal.sim._plant import Plant
from hal.sim.mujoco_model import build_platform_model
from shared.config import load_config
from shared.dynamics import DynamicsModel  # tests may import pc_host; hal/ may not
from shared.kinematics import Kinematics, universal_joint_frames
from tests.hal.sim_helpers import hold_command, run, static_forces

RNG = np.random.default_rng(7)
POSES = [np.zeros(6)] + [RNG.uniform([-.03, -.03, -.03, -.08, -.08, -.1],
                                     [.03, .03, .03, .08, .08, .1]) for _ in range(5)]


@pytest.fixture(scope="module")
def machine():
    return load_config().plant.machine


@pytest.fixture(scope="module")
def pm(machine):
    return build_platform_model(machine, timestep_s=0.0005)


def test_model_structure(pm, machine):
    m = pm.model
    assert (m.nq, m.nv, m.nu, m.neq) == (25, 24, 6, 6)     # 6 + 6 x 3 dof, 6 connects
    frames = universal_joint_frames(machine.geometry)
    assert np.allclose(pm.hinge_axes_m[:, 0], frames[:, 0])
    assert np.allclose(pm.hinge_axes_m[:, 1], frames[:, 1])
    # against the compiled inverse kinematics, not the numpy one the builder uses
    assert np.allclose(pm.neutral_lengths_m,
                       Kinematics(machine.geometry).leg_lengths(np.zeros(6)), atol=1e-14)
    assert m.body_mass[pm.platform_body] == machine.platform.mass_kg
    assert np.allclose(m.dof_armature[pm.slide_dof], machine.actuator.reflected_inertia_kg)
    assert np.allclose(m.dof_damping[pm.slide_dof], machine.actuator.damping_ns_per_m)


@pytest.mark.parametrize("pose", POSES)
def test_consistent_state_closes_the_loops(pm, machine, pose):
    rate = RNG.uniform(-0.2, 0.2, 6)
    d = mujoco.MjData(pm.model)
    pm.set_state(d, pose, rate)
    kin = Kinematics(machine.geometry)
    l, ld, _ = kin.leg_motion(pose, rate, np.zeros(6))
    assert np.allclose(pm.leg_lengths(d), l, atol=1e-12)
    assert np.allclose(pm.leg_rates(d), ld, atol=1e-12)
    assert pm.loop_closure_error_m(d).max() < 1e-12
    eq = d.efc_type[:d.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY
    assert np.abs(d.efc_vel[:d.nefc][eq]).max() < 1e-12     # velocities consistent too
    assert np.allclose(pm.pose(d), pose, atol=1e-12)
    assert np.allclose(pm.pose_rate(d), rate, atol=1e-12)


def test_hinges_follow_the_universal_joint_convention(pm, machine):
    d = mujoco.MjData(pm.model)
    pm.set_state(d, POSES[1])
    g = machine.geometry
    top = d.xpos[pm.platform_body] + g.platform_joints_m @ d.xmat[pm.platform_body].reshape(3, 3).T
    n = top - g.base_joints_m
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    for i, a in enumerate(pm.legs):
        first = d.xaxis[pm.model.dof_jntid[a.hinge1_dof]]
        second = d.xaxis[pm.model.dof_jntid[a.hinge2_dof]]
        assert np.allclose(first, pm.hinge_axes_m[i, 0], atol=1e-12)      # fixed in the base
        assert abs(second @ first) < 1e-12                                  # carried by it
        assert abs(second @ n[i]) < 1e-12          # the leg turns about both, spins about neither
        assert np.allclose(d.xmat[a.cylinder_body].reshape(3, 3)[:, 2], n[i], atol=1e-12)


def test_loop_closure_at_near_peak_force_stays_below_a_micrometre(make_sim):
    """2.6 kN pressed down on the platform, held by the legs at about 630 N each."""
    board = make_sim("plant.disturbance.force_n=[0, 0, -2600]", "plant.disturbance.duration_s=10")
    plant = board.port.plant
    plant._apply_disturbances(0)                    # so that static_forces sees the load
    lengths = plant.leg_lengths().copy()
    board.activate()
    command_of = hold_command(board, lengths, kp=4e5)
    assert np.abs(static_forces(board)).min() > 600.0
    worst, t_ns = 0.0, 0
    for _ in range(300):
        _, t_ns = run(board, command_of, t_ns, 1)
        worst = max(worst, plant.loop_closure_error_m().max())
    assert worst < 1e-6
    assert np.abs(plant.leg_lengths() - lengths).max() < 10e-6


def test_default_solref_would_sag(machine):
    """Why the closure is stiffened: MuJoCo's default constraint softness sags visibly."""
    plant = Plant(machine, None, max_step_s=0.0005, integrator="euler",
                  closure_timeconst_steps=40.0, closure_impedance=0.9)   # 0.02 s: the default
    plant.set_pose(np.zeros(6))
    plant.model.dof_frictionloss[plant.pm.slide_dof] = 1e4          # legs locked
    plant.advance(300_000_000, type("Off", (), {"lag_s": 0.0, "force_n": np.zeros(6)}))
    assert plant.loop_closure_error_m().max() > 1e-4


def test_neutral_held_by_a_leg_pd_stays_within_10_um(make_sim):
    """The plant holds still where it is told to. The feedforward is an oracle, not a
    controller: static_forces solves the plant's own (true, frictionless) forward dynamics
    for the forces that hold it at rest, which no controller knows; a stiff leg PD takes up
    the rest (dry friction, quantisation). What this tests is the plant and the board's
    data path (no drift, no creep of the closure), not the quality of a control law."""
    board = make_sim()
    lengths = board.port.plant.leg_lengths().copy()
    board.activate()
    command_of = hold_command(board, lengths)
    worst, t_ns = 0.0, 0
    for _ in range(1000):                                # 1 s at 1 ms
        _, t_ns = run(board, command_of, t_ns, 1)
        worst = max(worst, np.abs(board.port.plant.leg_lengths() - lengths).max())
    assert worst < 10e-6
    assert np.abs(board.port.plant.pose()).max() < 20e-6


def test_open_loop_forces_of_a_known_motion_are_followed(machine):
    """Independent check of the plant: the controller-side dynamics model's forces, applied
    open loop, reproduce its motion (no friction in either; forces at substep midpoints)."""
    nominal = load_config().machine
    model = DynamicsModel(nominal)
    kin = Kinematics(nominal.geometry)
    amp = np.array([0.02, -0.015, 0.02, 0.05, -0.04, 0.06])
    w = 2 * np.pi * np.array([1.1, 0.9, 1.3, 0.7, 1.2, 1.0])

    def motion(t):       # starts at rest at neutral
        return amp * (1 - np.cos(w * t)) / 2, amp * w * np.sin(w * t) / 2, \
            amp * w ** 2 * np.cos(w * t) / 2

    plant = Plant(nominal, None, max_step_s=0.0005, integrator="euler",
                  closure_timeconst_steps=2.0, closure_impedance=0.999)
    plant.set_pose(np.zeros(6))

    class Drive:
        lag_s = 0.0
        force_n = np.zeros(6)
    h_ns, worst, closure = 500_000, 0.0, 0.0
    for k in range(1000):                                # 0.5 s
        Drive.force_n = model.forces(*motion((k + 0.5) * h_ns * 1e-9))
        plant.advance(h_ns, Drive)
        worst = max(worst, np.abs(plant.leg_lengths() - kin.leg_lengths(
            motion((k + 1) * h_ns * 1e-9)[0])).max())
        closure = max(closure, plant.loop_closure_error_m().max())
    assert worst < 0.1e-3
    assert closure < 1e-6
    assert np.abs(motion(0.25)[0]).max() > 0.01          # the motion is not trivial
