"""The machine description and settings: TOML in layers, into frozen validated objects.

Layers: built-in defaults (the default machine) <- ``--config FILE`` <- ``--set key=value``.
Unknown keys are rejected with their full key path; every value is type- and range-checked;
rules across sections (stroke, watchdog, the law's gains at the period, DAC full scale,
encoder aliasing, timer, board) are checked too; all problems are reported together in one
:class:`shared.errors.ConfigError`.
The simulated plant is the nominal machine with its departures (``[plant.departures]``):
:func:`plant_departures` lists them, :func:`nominal_plant` turns them off.
"""

from shared.config._boards import BUILTIN_BOARDS, ENTRY_POINT_GROUP, plugin_boards
from shared.config._config import Config
from shared.config._control import (
    ControlConfig,
    SupervisorConfig,
    gain_problems,
    loop_radius,
    observer_bandwidth_hz,
    observer_gains,
)
from shared.config._departures import nominal_plant, plant_departures
from shared.config._dsp import WATCHDOG_MIN_PERIODS, DspConfig
from shared.config._hal import Departures, HalConfig, PlantConfig
from shared.config._host import HostConfig, TelemetryConfig
from shared.config._layout import circle_points, paired_hexapod_joints
from shared.config._load import config_to_toml, default_layer, load_config
from shared.config._lockstep import LockstepConfig, lockstep_problems
from shared.config._machine import (
    LENGTH_MAX_M,
    MACHINE_SECTIONS,
    Actuator,
    Cylinder,
    Geometry,
    Leg,
    Machine,
    Platform,
    Rod,
    World,
)
from shared.config._rules import ALIAS_MARGIN, COUNTS_PER_PERIOD_MAX
from shared.config._schema import Spec, describe, frozen_array, param, section
from shared.config._solver import KinematicsSettings

__all__ = [
    "ALIAS_MARGIN", "BUILTIN_BOARDS", "LENGTH_MAX_M", "COUNTS_PER_PERIOD_MAX", "ENTRY_POINT_GROUP",
    "MACHINE_SECTIONS", "WATCHDOG_MIN_PERIODS", "Actuator", "Config", "Cylinder", "Departures",
    "ControlConfig", "DspConfig", "gain_problems", "loop_radius", "observer_bandwidth_hz",
    "observer_gains", "Geometry", "HalConfig", "KinematicsSettings", "Leg",
    "Machine", "Platform", "PlantConfig", "Rod", "Spec", "SupervisorConfig", "World",
    "circle_points", "config_to_toml", "default_layer",
    "describe", "frozen_array", "load_config", "nominal_plant", "paired_hexapod_joints",
    "param", "plant_departures", "plugin_boards", "section",
    "HostConfig", "LockstepConfig", "TelemetryConfig", "lockstep_problems",
]
