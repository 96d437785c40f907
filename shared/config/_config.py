"""The root of the configuration: every section of the TOML file."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from shared.config._dpram import DpramConfig
from shared.config._hal import HalConfig, PlantConfig
from shared.config._machine import Actuator, Geometry, Leg, Machine, Platform, World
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
    one the simulated board simulates (the nominal one with ``[plant.*]`` overrides).
    """

    geometry: Geometry = section(Geometry, "joint coordinates and strokes")
    platform: Platform = section(Platform, "moving platform with payload")
    leg: Leg = section(Leg, "leg bodies")
    actuator: Actuator = section(Actuator, "ball-screw actuators and drives")
    world: World = section(World, "gravity")
    kinematics: KinematicsSettings = section(KinematicsSettings, "forward-kinematics solver")
    hal: HalConfig = section(HalConfig, "board backend")
    plant: PlantConfig = section(PlantConfig, "simulated plant (true parameters)")
    dpram: DpramConfig = section(DpramConfig, "dual-port RAM (shared-memory segment)")

    @property
    def machine(self) -> Machine:
        """The nominal machine."""
        return Machine(self.geometry, self.platform, self.leg, self.actuator, self.world)

    def _check(self) -> list[Problem]:
        """Rules across sections: the board's reference pose must lie within the nominal
        machine's stroke, or the zero offsets would be nonsense. (``hal.sim.initial_pose`` is
        checked against the plant's true geometry by the loader, once it has resolved it.)"""
        return [*self.geometry.stroke_problems("hal.homing.reference_pose",
                                               self.hal.homing.reference_pose, "[geometry]"),
                *self._condition_problems()]

    def _condition_problems(self) -> list[Problem]:
        """The FK's singularity bound must leave room above the neutral pose's own condition
        (same measure as the solver: 1-norm of J, which is [n_i, a_i x n_i] at neutral), or
        the forward kinematics would call the machine singular where it stands."""
        neutral = float(np.linalg.cond(self.geometry.neutral_jacobian(), 1))
        limit = self.kinematics.fk_condition_limit
        if limit < _CONDITION_MARGIN * neutral:
            return [Problem("kinematics.fk_condition_limit", f"{limit:g}",
                            f"at least {_CONDITION_MARGIN:g} x the neutral pose's condition "
                            f"{neutral:.4g} = {_CONDITION_MARGIN * neutral:.4g} (1-norm of J)")]
        return []
