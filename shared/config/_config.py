"""The root of the configuration: every section of the TOML file."""

from __future__ import annotations

from dataclasses import dataclass

from shared import geometry
from shared.config._control import ControlConfig, SupervisorConfig, gain_problems
from shared.config._dpram import DpramConfig
from shared.config._dsp import DspConfig, watchdog_problems
from shared.config._hal import HalConfig, PlantConfig
from shared.config._host import HostConfig, TelemetryConfig
from shared.config._lockstep import LockstepConfig
from shared.config._machine import Actuator, Geometry, Leg, Machine, Platform, World
from shared.config._rules import nominal_rules
from shared.config._schema import section
from shared.config._solver import KinematicsSettings
from shared.errors import Problem

# Poses across the workspace are worse conditioned than neutral (the default machine: 26.6 at
# neutral, ~28 along the paper trajectory); a bound below twice neutral leaves no workspace.
_CONDITION_MARGIN = 2.0


@dataclass(frozen=True, eq=False)
class Config:
    """The resolved configuration: built-in defaults <- file <- ``--set`` overrides.

    ``machine`` is the nominal machine the controller models; ``plant.machine`` is the true
    one the simulated board simulates (the nominal one changed by ``[plant.departures]``,
    then by the ``[plant.<section>]`` overrides).
    """

    geometry: Geometry = section(Geometry, "joint coordinates and strokes")
    platform: Platform = section(Platform, "moving platform with payload")
    leg: Leg = section(Leg, "leg bodies")
    actuator: Actuator = section(Actuator, "ball-screw actuators and drives")
    world: World = section(World, "gravity")
    kinematics: KinematicsSettings = section(KinematicsSettings, "forward-kinematics solver")
    dsp: DspConfig = section(DspConfig, "servo loop timing")
    hal: HalConfig = section(HalConfig, "board backend")
    plant: PlantConfig = section(PlantConfig, "simulated plant (true parameters)")
    dpram: DpramConfig = section(DpramConfig, "dual-port RAM (shared-memory segment)")
    control: ControlConfig = section(ControlConfig, "servo law of eq. (9) and its estimator")
    supervisor: SupervisorConfig = section(SupervisorConfig, "the servo's limits and stops")
    host: HostConfig = section(HostConfig, "the PC process: feeding, model cycle, approach")
    telemetry: TelemetryConfig = section(TelemetryConfig, "zenoh telemetry (loopback only)")
    lockstep: LockstepConfig = section(LockstepConfig, "the lock-step harness (spm sim)")

    @property
    def machine(self) -> Machine:
        """The nominal machine."""
        return Machine(self.geometry, self.platform, self.leg, self.actuator, self.world)

    def _check(self) -> list[Problem]:
        """Rules across sections: the board's reference pose must lie within the nominal
        machine's stroke, or the zero offsets would be nonsense. (The plant's power-up pose
        is checked against the plant's true geometry by the loader, once it has resolved it.)
        The board's watchdog must outlast the servo period with margin (see _dsp); the law's
        gains must keep the discrete loop stable at that period (_control); the DAC,
        encoder and timer rules are _rules'."""
        return [*self.geometry.stroke_problems("hal.homing.reference_pose",
                                               self.hal.homing.reference_pose, "[geometry]"),
                *self._condition_problems(),
                *watchdog_problems(self.dsp, self.hal.watchdog.timeout_s),
                *gain_problems(self.control, self.dsp.period_ns),
                *nominal_rules(self)]

    def _condition_problems(self) -> list[Problem]:
        """The FK's singularity bound must leave room above the neutral pose's own condition
        (``shared.geometry.condition_number``, the solver's measure), or the forward
        kinematics would call the machine singular where it stands."""
        neutral = float(geometry.condition_number(self.geometry.neutral_jacobian()))
        limit = self.kinematics.fk_condition_limit
        if limit < _CONDITION_MARGIN * neutral:
            return [Problem("kinematics.fk_condition_limit", f"{limit:g}",
                            f"at least {_CONDITION_MARGIN:g} x the neutral pose's condition "
                            f"{neutral:.4g} = {_CONDITION_MARGIN * neutral:.4g} (1-norm of J)")]
        return []
