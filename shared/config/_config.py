"""The root of the configuration: every section of the TOML file."""

from __future__ import annotations

from dataclasses import dataclass

from shared.config._hal import HalConfig, PlantConfig, pose_stroke_problems
from shared.config._machine import Actuator, Geometry, Leg, Machine, Platform, World
from shared.config._schema import section
from shared.config._solver import KinematicsSettings
from shared.errors import Problem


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

    @property
    def machine(self) -> Machine:
        """The nominal machine."""
        return Machine(self.geometry, self.platform, self.leg, self.actuator, self.world)

    def _check(self) -> list[Problem]:
        """Rules across sections: the board's reference pose must lie within the nominal
        machine's stroke, or the zero offsets would be nonsense. (``hal.sim.initial_pose``
        is checked against the plant's true geometry when the simulated board opens: the
        loader resolves the true machine only after these checks.)"""
        return pose_stroke_problems("hal.homing.reference_pose", self.geometry,
                                    self.hal.homing.reference_pose, "[geometry]")
