"""The simulated board's plant: MuJoCo data of the true machine, advanced in substeps
under the amplifiers' forces, with external disturbances and motor brakes."""

from __future__ import annotations

import mujoco
import numpy as np

from hal.sim._disturbance import Disturbance
from hal.sim.mujoco_model import PlatformModel, build_platform_model
from shared.clock import seconds_to_ns

_BADQPOS, _BADQVEL, _BADQACC = (int(mujoco.mjtWarning.mjWARN_BADQPOS),
                                int(mujoco.mjtWarning.mjWARN_BADQVEL),
                                int(mujoco.mjtWarning.mjWARN_BADQACC))


class Plant:
    """The true machine in MuJoCo. ``time_ns`` is plant time (0 at power-up).

    ``advance(duration_ns, amplifiers)`` runs ceil(duration / max_step) equal substeps no
    longer than ``max_step_s``, the amplifiers' forces held (or lagging) within them.
    """

    def __init__(self, machine, coulomb_friction_n, *, max_step_s: float, integrator: str,
                 closure_timeconst_steps: float, closure_impedance: float,
                 brake_force_n: float = 0.0):
        self.pm: PlatformModel = build_platform_model(
            machine, timestep_s=max_step_s, coulomb_friction_n=coulomb_friction_n,
            integrator=integrator, closure_timeconst_steps=closure_timeconst_steps,
            closure_impedance=closure_impedance)
        self.model = self.pm.model          # this plant's own copy: it retunes opt.timestep
        self.data = mujoco.MjData(self.model)
        self.max_step_ns = seconds_to_ns(max_step_s)
        self.time_ns = 0
        self.coulomb_n = np.asarray(coulomb_friction_n, float).copy()
        self.brake_force_n = float(brake_force_n)
        self.disturbances: list[Disturbance] = []
        self._wrench = np.zeros(6)
        self._wrench_on = False
        self._xfrc = self.data.xfrc_applied[self.pm.platform_body]
        self._ctrl = self.data.ctrl
        assert list(self.pm.actuators) == list(range(6)), "ctrl[:] is written as the legs' forces"
        self._slide_dof = self.pm.slide_dof
        self._h_ns = -1
        self._warnings = self.data.warning
        self.diverged = False       # latched: the simulation blew up (and MuJoCo reset it)

    def set_pose(self, pose, pose_rate=None) -> None:
        """Put every joint consistent with a platform pose (and rate)."""
        self.pm.set_state(self.data, pose, pose_rate)

    def set_brakes(self, engaged: np.ndarray) -> None:
        """Holding brakes (6,) bool: an engaged one adds ``brake_force_n`` of dry friction."""
        self.model.dof_frictionloss[self._slide_dof] = self.coulomb_n + engaged * self.brake_force_n

    def advance(self, duration_ns: int, amplifiers) -> None:
        """Advance by ``duration_ns`` (>= 0) under the amplifiers' forces."""
        if duration_ns <= 0:
            return
        n = -(-duration_ns // self.max_step_ns)
        h_ns = duration_ns / n
        if h_ns != self._h_ns:
            self._h_ns = h_ns
            self.model.opt.timestep = h_ns * 1e-9
        h_s = h_ns * 1e-9
        m, d, t0, step = self.model, self.data, self.time_ns, mujoco.mj_step
        ctrl, force, lag = self._ctrl, amplifiers.force_n, amplifiers.lag_s > 0.0
        if not lag:
            ctrl[:] = force          # held for the whole advance (actuators 0..5 = legs)
        for k in range(n):
            if lag:
                amplifiers.advance(h_s)
                ctrl[:] = force
            if self.disturbances:
                self._apply_disturbances(t0 + round(k * h_ns))
            step(m, d)
        self.time_ns = t0 + duration_ns
        w = self._warnings
        if w[_BADQPOS].number or w[_BADQVEL].number or w[_BADQACC].number:
            self.diverged = True                # MuJoCo reset the state after a blow-up

    def _apply_disturbances(self, t_ns: int) -> None:
        w = self._wrench
        w[:] = 0.0
        on = False
        for dist in self.disturbances:
            on |= dist.add_into(t_ns, w)
        if on or self._wrench_on:
            self._xfrc[:] = w
            self._wrench_on = on

    # ---- truth, for tests and telemetry --------------------------------------------------
    def leg_lengths(self) -> np.ndarray:
        return self.pm.leg_lengths(self.data)

    def leg_rates(self) -> np.ndarray:
        return self.pm.leg_rates(self.data)

    def pose(self) -> np.ndarray:
        return self.pm.pose(self.data)

    def pose_into(self, out: np.ndarray) -> np.ndarray:
        return self.pm.pose_into(self.data, out)

    def pose_rate(self) -> np.ndarray:
        return self.pm.pose_rate(self.data)

    def loop_closure_error_m(self) -> np.ndarray:
        return self.pm.loop_closure_error_m(self.data)
