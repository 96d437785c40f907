"""The one MuJoCo model builder of the machine: a closed-chain 6-UPS platform from a Machine.

Model (all SI, base frame at the centre of the base joints' plane, z up):

- the platform is a free body whose frame is O_u (at neutral: [0, 0, neutral_height_m]);
- leg i is a cylinder on a two-hinge universal joint at base joint b_i and a rod on a slide
  joint inside it; the hinge axes follow ``shared.geometry.universal_joint_frames``: the
  first, a1_i = e_z x n0_i / |.|, fixed in the base; the second, n0_i x a1_i at neutral,
  carried by the first; the cylinder frame has z along the neutral leg direction n0_i;
- the slide coordinate *is* the leg length (joint ``ref`` = neutral length, rod frame at the
  platform joint centre), with the actuator's reflected inertia as armature, its viscous
  damping, Coulomb friction as frictionloss and the stroke ends as joint limits;
- the loop of each leg is closed at the platform joint by a ``connect`` equality (3
  constraints; 24 dof - 18 = 6 free). MuJoCo's default solref (0.02 s) lets it sag by about
  a millimetre; a time constant of two steps (the smallest MuJoCo accepts) and a high
  impedance (solimp 0.999) keep the closure error below a micrometre under load. The slides'
  dry friction gets the same time constant and a higher impedance, or a braked leg would
  creep at cm/s;
- one motor per slide: ctrl is the leg force in N (saturation is the amplifier's business).

The model is independent of the controller's dynamic model (shared/dynamics), which is the
point: the dynamics tests use it as their reference.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from shared import geometry
from shared.config import Machine
from shared.errors import ConfigError, Problem

INTEGRATORS = {"euler": "Euler", "rk4": "RK4", "implicit": "implicit",
               "implicitfast": "implicitfast"}
_MIN_MASS_KG = 1e-6      # MuJoCo refuses massless moving bodies; a massless config body gets this
_MIN_INERTIA_KGM2 = 1e-9
# Dry friction (Coulomb, and the motor brake) is a soft constraint too: at 0.999 a braked leg
# under its share of the weight creeps by ~30 um/s, at 0.9999 by ~3 um in the first second.
_FRICTION_IMPEDANCE = 0.9999


@dataclass(frozen=True)
class LegAddresses:
    """Where leg i lives in the model: qpos/dof addresses of its joints, ids of its parts."""

    hinge1_qpos: int
    hinge1_dof: int
    hinge2_qpos: int
    hinge2_dof: int
    slide_qpos: int
    slide_dof: int
    actuator: int
    cylinder_body: int
    rod_body: int
    equality: int


@dataclass(frozen=True, eq=False)
class PlatformModel:
    """A built model and its address maps. ``model`` is MuJoCo's (mutable) object: a user
    that changes it (e.g. ``opt.timestep``) should work on ``copy.copy(model)``.

    Arrays: ``slide_qpos``, ``slide_dof``, ``actuators`` (6,) int; ``hinge_axes_m`` (6, 2, 3)
    first and second hinge axis in the base frame at neutral; ``neutral_lengths_m`` (6,).
    """

    model: mujoco.MjModel
    machine: Machine
    legs: tuple[LegAddresses, ...]
    platform_body: int
    free_qpos: int
    free_dof: int
    slide_qpos: np.ndarray
    slide_dof: np.ndarray
    actuators: np.ndarray
    hinge_axes_m: np.ndarray
    neutral_lengths_m: np.ndarray
    cylinder_frames: np.ndarray  # (6, 3, 3) columns [a1, n0 x a1, n0]: local -> base

    # ---- state from a pose ------------------------------------------------------------
    def consistent_state(self, pose, pose_rate=None) -> tuple[np.ndarray, np.ndarray]:
        """(qpos (nq,), qvel (nv,)) of every joint consistent with a platform pose and rate.

        pose = [x, y, z, alpha, beta, gamma] relative to neutral (m, rad); pose_rate its time
        derivative (zero if None). Loops are closed exactly, so the plant starts at rest
        (or in motion) without a constraint transient.
        """
        pose = np.asarray(pose, dtype=float)
        rate = np.zeros(6) if pose_rate is None else np.asarray(pose_rate, dtype=float)
        leg = geometry.legs(self.machine.geometry, pose)
        twist = geometry.platform_twist(pose, rate)
        move = geometry.leg_velocities(leg, twist)
        th1, th2, th1d, th2d = geometry.universal_joint_angles(
            self.cylinder_frames.transpose(0, 2, 1), leg.directions, move.direction_rates)
        rot, p, omega = leg.rotation, leg.position_m, twist[3:]

        qpos = np.array(self.model.qpos0, dtype=float)
        qvel = np.zeros(self.model.nv)
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, rot.ravel())
        qpos[self.free_qpos:self.free_qpos + 3] = p
        qpos[self.free_qpos + 3:self.free_qpos + 7] = quat
        qvel[self.free_dof:self.free_dof + 3] = rate[:3]     # linear: world frame
        qvel[self.free_dof + 3:self.free_dof + 6] = rot.T @ omega  # angular: body frame
        for i, a in enumerate(self.legs):
            qpos[a.hinge1_qpos], qpos[a.hinge2_qpos] = th1[i], th2[i]
            qpos[a.slide_qpos] = leg.lengths_m[i]
            qvel[a.hinge1_dof], qvel[a.hinge2_dof] = th1d[i], th2d[i]
            qvel[a.slide_dof] = move.rates_mps[i]
        return qpos, qvel

    def set_state(self, data: mujoco.MjData, pose, pose_rate=None) -> None:
        """Put ``data`` at a pose and rate (all joints consistent), zero accelerations, forward."""
        qpos, qvel = self.consistent_state(pose, pose_rate)
        data.qpos[:] = qpos
        data.qvel[:] = qvel
        data.qacc_warmstart[:] = 0.0
        data.act[:] = 0.0
        mujoco.mj_forward(self.model, data)

    # ---- readings from a state -----------------------------------------------------------
    def leg_lengths(self, data: mujoco.MjData) -> np.ndarray:
        """True leg lengths (6,), m (the slide coordinates)."""
        return data.qpos[self.slide_qpos]

    def leg_rates(self, data: mujoco.MjData) -> np.ndarray:
        """True leg extension rates (6,), m/s."""
        return data.qvel[self.slide_dof]

    def pose(self, data: mujoco.MjData) -> np.ndarray:
        """Platform pose (6,) [x, y, z, alpha, beta, gamma] relative to neutral, m and rad."""
        return self.pose_into(data, np.empty(6))

    def pose_into(self, data: mujoco.MjData, out: np.ndarray) -> np.ndarray:
        """``pose`` written into ``out`` (6,) (the board's truth, every tick); returns it."""
        q = data.qpos[self.free_qpos:self.free_qpos + 7]
        rot = np.empty(9)
        mujoco.mju_quat2Mat(rot, q[3:])
        out[:3] = q[:3]
        out[2] -= self.machine.geometry.neutral_height_m
        out[3:] = geometry.euler_angles(rot.reshape(3, 3))
        return out

    def pose_rate(self, data: mujoco.MjData) -> np.ndarray:
        """Platform pose rate (6,): [x_d, y_d, z_d, alpha_d, beta_d, gamma_d], m/s and rad/s."""
        pose = self.pose(data)
        rot = geometry.rotation_matrix(*pose[3:])
        w_body = data.qvel[self.free_dof + 3:self.free_dof + 6]
        out = np.empty(6)
        out[:3] = data.qvel[self.free_dof:self.free_dof + 3]
        out[3:] = np.linalg.solve(geometry.euler_rate_matrix(pose[4], pose[5]), rot @ w_body)
        return out

    def loop_closure_error_m(self, data: mujoco.MjData) -> np.ndarray:
        """Distance (6,) between each rod's tip and its platform joint, m (needs mj_kinematics)."""
        plat = data.xpos[self.platform_body] + (
            self.machine.geometry.platform_joints_m @ data.xmat[self.platform_body].reshape(3, 3).T)
        tips = data.xpos[[a.rod_body for a in self.legs]]
        return np.linalg.norm(tips - plat, axis=1)


def build_platform_model(machine: Machine, *, timestep_s: float,
                         coulomb_friction_n=None, integrator: str = "euler",
                         closure_timeconst_steps: float = 2.0,
                         closure_impedance: float = 0.999,
                         end_stops: bool = True) -> PlatformModel:
    """The MuJoCo model of ``machine`` (true or nominal) with its address maps.

    timestep_s: MuJoCo step, s (the closure's time constant is ``closure_timeconst_steps``
    times it); coulomb_friction_n: (6,) dry friction per slide, N (none if None);
    integrator: one of INTEGRATORS; closure_impedance: solimp d0 = dwidth of the loop-closure
    constraints (0.9 is MuJoCo's default; closer to 1 is stiffer); end_stops: slide limits at
    the stroke ends. Raises ConfigError if MuJoCo refuses the machine.
    """
    if integrator not in INTEGRATORS:
        raise ConfigError([Problem("integrator", repr(integrator),
                                   "one of " + ", ".join(INTEGRATORS))], "MuJoCo plant")
    friction = np.zeros(6) if coulomb_friction_n is None else np.asarray(coulomb_friction_n, float)
    g = machine.geometry
    lengths = g.leg_lengths_m()
    frames = geometry.universal_joint_frames(g).transpose(0, 2, 1)   # columns: local -> base
    xml = _xml(machine, timestep_s, friction, integrator, closure_timeconst_steps,
               closure_impedance, end_stops, frames, lengths)
    try:
        model = mujoco.MjModel.from_xml_string(xml)
    except ValueError as exc:
        raise ConfigError([Problem("plant model", str(exc).strip(), "a model MuJoCo accepts")],
                          "MuJoCo plant") from exc

    def jid(name):
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)

    def bid(name):
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)

    legs = []
    for i in range(6):
        h1, h2, s = jid(f"leg{i}_hinge1"), jid(f"leg{i}_hinge2"), jid(f"leg{i}_slide")
        legs.append(LegAddresses(
            int(model.jnt_qposadr[h1]), int(model.jnt_dofadr[h1]),
            int(model.jnt_qposadr[h2]), int(model.jnt_dofadr[h2]),
            int(model.jnt_qposadr[s]), int(model.jnt_dofadr[s]),
            mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, f"leg{i}"),
            bid(f"leg{i}_cylinder"), bid(f"leg{i}_rod"),
            mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_EQUALITY, f"leg{i}_closure")))
    free = jid("platform_free")
    axes = np.stack([frames[:, :, 0], frames[:, :, 1]], axis=1)
    for arr in (axes, lengths, frames):
        arr.setflags(write=False)
    return PlatformModel(
        model=model, machine=machine, legs=tuple(legs), platform_body=bid("platform"),
        free_qpos=int(model.jnt_qposadr[free]), free_dof=int(model.jnt_dofadr[free]),
        slide_qpos=np.array([a.slide_qpos for a in legs]),
        slide_dof=np.array([a.slide_dof for a in legs]),
        actuators=np.array([a.actuator for a in legs]),
        hinge_axes_m=axes, neutral_lengths_m=lengths, cylinder_frames=frames)


def _f(*values) -> str:
    return " ".join(repr(float(v)) for v in values)


def _xml(machine, timestep_s, friction, integrator, tc_steps, impedance, end_stops,
         frames, lengths) -> str:
    g, p, cyl, rod, act = (machine.geometry, machine.platform, machine.leg.cylinder,
                           machine.leg.rod, machine.actuator)
    inertia = p.inertia_kgm2
    solref = _f(tc_steps * timestep_s, 1.0)
    solimp = _f(impedance, impedance, 0.001, 0.5, 2)
    solimp_friction = _f(_FRICTION_IMPEDANCE, _FRICTION_IMPEDANCE, 0.001, 0.5, 2)
    quat = np.empty(4)
    legs = []
    for i in range(6):
        mujoco.mju_mat2Quat(quat, np.ascontiguousarray(frames[i]).ravel())
        limit = (f'limited="true" range="{_f(g.leg_length_min_m, g.leg_length_max_m)}"'
                 if end_stops else 'limited="false"')
        legs.append(f"""
    <body name="leg{i}_cylinder" pos="{_f(*g.base_joints_m[i])}" quat="{_f(*quat)}">
      <joint name="leg{i}_hinge1" type="hinge" axis="1 0 0"/>
      <joint name="leg{i}_hinge2" type="hinge" axis="0 1 0"/>
      <inertial pos="{_f(0, 0, cyl.com_from_base_joint_m)}" mass="{_f(max(cyl.mass_kg, _MIN_MASS_KG))}"
        diaginertia="{_f(*[max(x, _MIN_INERTIA_KGM2) for x in (cyl.inertia_transverse_kgm2,
                          cyl.inertia_transverse_kgm2, cyl.inertia_axial_kgm2)])}"/>
      <geom type="capsule" fromto="0 0 0 0 0 {_f(2 * cyl.com_from_base_joint_m)}" size="0.03"/>
      <body name="leg{i}_rod" pos="{_f(0, 0, lengths[i])}">
        <joint name="leg{i}_slide" type="slide" axis="0 0 1" ref="{_f(lengths[i])}"
          armature="{_f(act.reflected_inertia_kg)}" damping="{_f(act.damping_ns_per_m)}"
          frictionloss="{_f(friction[i])}" solreffriction="{solref}"
          solimpfriction="{solimp_friction}" {limit}/>
        <inertial pos="{_f(0, 0, -rod.com_from_platform_joint_m)}" mass="{_f(max(rod.mass_kg, _MIN_MASS_KG))}"
          diaginertia="{_f(*[max(x, _MIN_INERTIA_KGM2) for x in (rod.inertia_transverse_kgm2,
                            rod.inertia_transverse_kgm2, rod.inertia_axial_kgm2)])}"/>
        <geom type="capsule" fromto="0 0 0 0 0 {_f(-2 * rod.com_from_platform_joint_m)}" size="0.015"/>
      </body>
    </body>""")
    closures = "".join(
        f'\n    <connect name="leg{i}_closure" body1="leg{i}_rod" body2="platform" anchor="0 0 0"'
        f' solref="{solref}" solimp="{solimp}"/>' for i in range(6))
    motors = "".join(f'\n    <motor name="leg{i}" joint="leg{i}_slide" gear="1"/>'
                     for i in range(6))
    return f"""<mujoco model="spm_6_6">
  <compiler angle="radian" inertiafromgeom="false"/>
  <option timestep="{_f(timestep_s)}" integrator="{INTEGRATORS[integrator]}"
    gravity="{_f(0, 0, -machine.world.gravity_mps2)}">
    <flag contact="disable"/>
  </option>
  <default><geom contype="0" conaffinity="0" group="1"/></default>
  <worldbody>
    <body name="platform" pos="{_f(0, 0, g.neutral_height_m)}">
      <freejoint name="platform_free"/>
      <inertial pos="{_f(*p.com_m)}" mass="{_f(p.mass_kg)}"
        fullinertia="{_f(inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1],
                         inertia[0, 2], inertia[1, 2])}"/>
      <geom type="cylinder" size="0.25 0.015" pos="0 0 -0.015"/>
    </body>{"".join(legs)}
  </worldbody>
  <equality>{closures}
  </equality>
  <actuator>{motors}
  </actuator>
</mujoco>
"""
