"""An independent reference for the inverse dynamics: the same machine as a MuJoCo model.

Closed-chain model built from the Machine: a free platform body (mass, COM, full inertia);
per leg a cylinder body at b_i (body frame x = a1_i, y = n0_i x a1_i, z = n0_i) on two
hinges (x, then the carried y: the universal-joint convention of
shared.geometry.universal_joint_frames, written again here so that the oracle shares no code
with the model under test), a rod child body on a slide along z with the
actuator's reflected inertia as armature and its viscous friction as damping; each loop
closed by a ``connect`` equality between the rod's tip site and the platform-joint site.
No geoms, no contacts, no joint limits, no friction loss.

Given a platform motion, the joint state is made consistent with the loop closures:
positions in closed form (the slide is the leg length, the hinge angles follow from the leg
direction), velocities and accelerations of the leg joints by solving MuJoCo's own connect
Jacobians. The six slide forces f then follow from

    M qacc + qfrc_bias - qfrc_passive = B f + J_c^T lambda        (24 equations, 24 unknowns)

with M from mj_fullM (armature included), qfrc_bias from RNE (Coriolis, centrifugal,
gravity) and qfrc_passive the slide damping (which RNE leaves out).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from shared.config import Machine


def _fmt(v) -> str:
    return " ".join(f"{float(x):.17g}" for x in np.ravel(v))


def _first_hinge_axes(n0: np.ndarray) -> np.ndarray:
    """(6, 3) first hinge axes of the universal joints: horizontal, e_z x n0 normalised."""
    a1 = np.column_stack([-n0[:, 1], n0[:, 0], np.zeros(len(n0))])
    return a1 / np.linalg.norm(a1, axis=1, keepdims=True)


def _diag(body) -> str:
    """Principal inertias of an axisymmetric leg body in its frame (z along the leg)."""
    return _fmt([body.inertia_transverse_kgm2, body.inertia_transverse_kgm2,
                 body.inertia_axial_kgm2])


def reference_xml(machine: Machine) -> str:
    """MJCF text of the closed-chain machine (see module docstring)."""
    g = machine.geometry
    plat, cyl, rod, act = machine.platform, machine.leg.cylinder, machine.leg.rod, machine.actuator
    base = np.asarray(g.base_joints_m)
    top = np.asarray(g.platform_joints_m) + [0.0, 0.0, g.neutral_height_m]
    n0 = (top - base) / np.linalg.norm(top - base, axis=1, keepdims=True)
    a1 = _first_hinge_axes(n0)
    inertia = np.asarray(plat.inertia_kgm2)
    full = [inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2],
            inertia[1, 2]]
    legs, sites, eqs = [], [], []
    for i in range(6):
        legs.append(f"""
    <body name="cyl{i}" pos="{_fmt(base[i])}"
      xyaxes="{_fmt(a1[i])} {_fmt(np.cross(n0[i], a1[i]))}">
      <joint name="u1_{i}" type="hinge" axis="1 0 0"/>
      <joint name="u2_{i}" type="hinge" axis="0 1 0"/>
      <inertial pos="0 0 {cyl.com_from_base_joint_m!r}" mass="{cyl.mass_kg!r}"
        diaginertia="{_diag(cyl)}"/>
      <body name="rod{i}">
        <joint name="s{i}" type="slide" axis="0 0 1" armature="{act.reflected_inertia_kg!r}"
          damping="{act.damping_ns_per_m!r}"/>
        <inertial pos="0 0 {-rod.com_from_platform_joint_m!r}" mass="{rod.mass_kg!r}"
          diaginertia="{_diag(rod)}"/>
        <site name="tip{i}"/>
      </body>
    </body>""")
        sites.append(f'      <site name="pj{i}" pos="{_fmt(g.platform_joints_m[i])}"/>')
        eqs.append(f'    <connect site1="tip{i}" site2="pj{i}"/>')
    return f"""<mujoco model="spm_reference">
  <compiler angle="radian" inertiafromgeom="false" balanceinertia="false"/>
  <option gravity="0 0 {-machine.world.gravity_mps2!r}" timestep="0.001">
    <flag contact="disable" energy="enable"/>
  </option>
  <worldbody>{''.join(legs)}
    <body name="platform" pos="0 0 {g.neutral_height_m!r}">
      <freejoint name="platform"/>
      <inertial pos="{_fmt(plat.com_m)}" mass="{plat.mass_kg!r}" fullinertia="{_fmt(full)}"/>
{chr(10).join(sites)}
    </body>
  </worldbody>
  <equality>
{chr(10).join(eqs)}
  </equality>
</mujoco>
"""


def rotation_and_rates(pose, rate, acc) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """R = Rz(gamma) Ry(beta) Rx(alpha), omega and omega_dot (base frame), by their own route.

    omega = gamma_d e_z + beta_d Rz e_y + alpha_d Rz Ry e_x (angular velocities compose).
    """
    al, be, ga = pose[3:]
    rz = Rotation.from_euler("z", ga).as_matrix()
    rzy = rz @ Rotation.from_euler("y", be).as_matrix()
    rot = rzy @ Rotation.from_euler("x", al).as_matrix()
    ez, ey, ex = np.array([0.0, 0.0, 1.0]), rz[:, 1], rzy[:, 0]
    w_z = rate[5] * ez
    w_zy = w_z + rate[4] * ey
    omega = w_zy + rate[3] * ex
    omega_dot = (acc[5] * ez + acc[4] * ey + rate[4] * np.cross(w_z, ey)
                 + acc[3] * ex + rate[3] * np.cross(w_zy, ex))
    return rot, omega, omega_dot


@dataclass(frozen=True)
class ReferenceSolve:
    """MuJoCo's answer at one state and how consistent the state was."""

    forces_n: np.ndarray  # (6,) slide forces
    slide: np.ndarray  # (3, 6) slide positions, rates, accelerations (m, m/s, m/s^2)
    position_residual_m: float  # max |tip - platform joint|
    efc_residual_m: float  # max |efc_pos| of the connect rows
    velocity_residual: float  # max |J_c qvel| (after solving the leg rates), m/s
    given_velocity_residual: float  # max |J_c qvel| of the qvel passed in, m/s
    acceleration_residual: float  # max constraint acceleration, m/s^2
    energy_j: tuple[float, float]  # MuJoCo's (kinetic, potential), if enabled


@dataclass(frozen=True)
class ChainLayout:
    """Where a closed-chain model keeps the platform, the slides and the loop-closure points.

    ``tips`` and ``joints``: per leg (body id, point in that body's frame) of the rod's tip
    and of the platform joint; the two must coincide.
    """

    free_qpos: int
    free_dof: int
    slide_qpos: np.ndarray
    slide_dof: np.ndarray
    tips: tuple[tuple[int, np.ndarray], ...]
    joints: tuple[tuple[int, np.ndarray], ...]


def _points(d, pts) -> np.ndarray:
    return np.array([d.xpos[b] + d.xmat[b].reshape(3, 3) @ p for b, p in pts])


def _jacobian(m, d, layout: ChainLayout) -> np.ndarray:
    """J_c (18, nv): tip minus platform-joint point Jacobians, from MuJoCo."""
    jc = np.zeros((18, m.nv))
    jp, jq = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    tips, joints = _points(d, layout.tips), _points(d, layout.joints)
    for i in range(6):
        mujoco.mj_jac(m, d, jp, None, tips[i], layout.tips[i][0])
        mujoco.mj_jac(m, d, jq, None, joints[i], layout.joints[i][0])
        jc[3 * i:3 * i + 3] = jp - jq
    return jc


def _point_acceleration(m, d, body: int, point_world: np.ndarray) -> np.ndarray:
    """Classical linear acceleration of a point fixed in ``body`` (after mj_rnePostConstraint).

    mjOBJ_XBODY: the body frame (mjOBJ_BODY would be its COM frame).
    """
    acc, vel = np.empty(6), np.empty(6)
    mujoco.mj_objectAcceleration(m, d, mujoco.mjtObj.mjOBJ_XBODY, body, acc, 0)
    mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_XBODY, body, vel, 0)
    arm = point_world - d.xpos[body]
    return acc[3:] + np.cross(acc[:3], arm) + np.cross(vel[:3], np.cross(vel[:3], arm))


def _constraint_acceleration(m, d, layout: ChainLayout, qacc: np.ndarray) -> np.ndarray:
    """Tip minus platform-joint accelerations (18,) for ``qacc`` (gravity offsets cancel)."""
    d.qacc[:] = qacc
    mujoco.mj_rnePostConstraint(m, d)
    tips, joints = _points(d, layout.tips), _points(d, layout.joints)
    return np.concatenate([
        _point_acceleration(m, d, layout.tips[i][0], tips[i])
        - _point_acceleration(m, d, layout.joints[i][0], joints[i]) for i in range(6)])


def closed_chain_forces(m, d, layout: ChainLayout, qpos, qvel, acc_lin, acc_ang_local,
                        solve_rates: bool = True) -> ReferenceSolve:
    """Slide forces of a closed-chain model at (qpos, qvel) with the platform's accelerations.

    ``qpos`` must close the loops; the leg joints' rates (if ``solve_rates``) and
    accelerations are solved from J_c qvel = 0 and J_c qacc + J_c_dot qvel = 0 with the
    free joint's given. Then M qacc + qfrc_bias - qfrc_passive = B f + J_c^T lambda.
    """
    qvel = np.array(qvel, dtype=float)
    free = np.arange(layout.free_dof, layout.free_dof + 6)
    legs = np.setdiff1d(np.arange(m.nv), free)
    d.qpos[:], d.qvel[:] = qpos, qvel
    mujoco.mj_forward(m, d)
    jc = _jacobian(m, d, layout)
    given_res = float(np.max(np.abs(jc @ qvel)))
    if solve_rates:
        qvel[legs] = np.linalg.solve(jc[:, legs], -jc[:, free] @ qvel[free])
        d.qvel[:] = qvel
        mujoco.mj_forward(m, d)
    qacc = np.zeros(m.nv)
    qacc[free[:3]], qacc[free[3:]] = acc_lin, acc_ang_local
    bias = _constraint_acceleration(m, d, layout, qacc)  # leg qacc = 0
    qacc[legs] = np.linalg.solve(jc[:, legs], -bias)
    acc_res = float(np.max(np.abs(_constraint_acceleration(m, d, layout, qacc))))
    full_m = np.zeros((m.nv, m.nv))
    _full_m(m, d, full_m)
    rhs = full_m @ qacc + d.qfrc_bias - d.qfrc_passive
    select = np.zeros((m.nv, 6))
    select[layout.slide_dof, np.arange(6)] = 1.0
    sol = np.linalg.solve(np.hstack([select, jc.T]), rhs)
    pos_res = float(np.max(np.abs(_points(d, layout.tips) - _points(d, layout.joints))))
    eq_rows = d.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY
    efc_res = float(np.max(np.abs(d.efc_pos[eq_rows]))) if eq_rows.any() else np.nan
    return ReferenceSolve(
        forces_n=sol[:6],
        slide=np.stack([d.qpos[layout.slide_qpos], qvel[layout.slide_dof],
                        qacc[layout.slide_dof]]),
        position_residual_m=pos_res, efc_residual_m=efc_res,
        velocity_residual=float(np.max(np.abs(jc @ qvel))), given_velocity_residual=given_res,
        acceleration_residual=acc_res, energy_j=(float(d.energy[1]), float(d.energy[0])))


class MujocoReference:
    """The closed-chain MuJoCo model of one machine (reference_xml) and its solve."""

    def __init__(self, machine: Machine):
        self.machine = machine
        self.model = mujoco.MjModel.from_xml_string(reference_xml(machine))
        self.data = mujoco.MjData(self.model)
        m = self.model

        def jid(name):
            return mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)

        def site(name):
            k = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, name)
            return int(m.site_bodyid[k]), np.array(m.site_pos[k])

        self.hinge_q = np.array([[m.jnt_qposadr[jid(f"u{k}_{i}")] for i in range(6)]
                                 for k in (1, 2)])
        self.layout = ChainLayout(
            free_qpos=int(m.jnt_qposadr[jid("platform")]),
            free_dof=int(m.jnt_dofadr[jid("platform")]),
            slide_qpos=np.array([m.jnt_qposadr[jid(f"s{i}")] for i in range(6)]),
            slide_dof=np.array([m.jnt_dofadr[jid(f"s{i}")] for i in range(6)]),
            tips=tuple(site(f"tip{i}") for i in range(6)),
            joints=tuple(site(f"pj{i}") for i in range(6)))
        g = machine.geometry
        base = np.asarray(g.base_joints_m)
        top = np.asarray(g.platform_joints_m) + [0.0, 0.0, g.neutral_height_m]
        n0 = (top - base) / np.linalg.norm(top - base, axis=1, keepdims=True)
        a1 = _first_hinge_axes(n0)
        self.frames = np.stack([a1, np.cross(n0, a1), n0], axis=1)

    def solve(self, pose, rate, acc) -> ReferenceSolve:
        """Slide forces for the platform motion (pose, pose rate, pose acceleration)."""
        m, lay = self.model, self.layout
        pose, rate, acc = (np.asarray(x, dtype=float) for x in (pose, rate, acc))
        g = self.machine.geometry
        rot, omega, omega_dot = rotation_and_rates(pose, rate, acc)
        t = np.array([pose[0], pose[1], g.neutral_height_m + pose[2]])
        legs = t + np.asarray(g.platform_joints_m) @ rot.T - np.asarray(g.base_joints_m)
        length = np.linalg.norm(legs, axis=1)
        comp = np.einsum("ikj,ij->ik", self.frames, legs / length[:, None])  # n1, n2, n3
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, rot.ravel())
        qpos = m.qpos0.copy()
        qpos[lay.free_qpos:lay.free_qpos + 3] = t
        qpos[lay.free_qpos + 3:lay.free_qpos + 7] = quat
        qpos[self.hinge_q[0]] = np.arctan2(-comp[:, 1], comp[:, 2])
        qpos[self.hinge_q[1]] = np.arcsin(comp[:, 0])
        qpos[lay.slide_qpos] = length
        qvel = np.zeros(m.nv)
        qvel[lay.free_dof:lay.free_dof + 3] = rate[:3]
        qvel[lay.free_dof + 3:lay.free_dof + 6] = rot.T @ omega  # local frame
        return closed_chain_forces(m, self.data, lay, qpos, qvel, acc[:3], rot.T @ omega_dot)


def _full_m(m, d, out: np.ndarray) -> None:
    """mj_fullM across MuJoCo versions: (m, d, dst) from 4.0, (m, dst, qM) before."""
    try:
        mujoco.mj_fullM(m, d, out)
    except TypeError:
        mujoco.mj_fullM(m, out, d.qM)
