"""The machine description and settings: TOML in layers, into frozen validated objects.

Layers: built-in defaults (the default machine) <- ``--config FILE`` <- ``--set key=value``.
Unknown keys are rejected with their full key path; every value is type- and range-checked;
all problems are reported together in one :class:`shared.errors.ConfigError`.
"""

from shared.config._config import Config
from shared.config._dsp import WATCHDOG_MIN_PERIODS, DspConfig
from shared.config._hal import HalConfig, PlantConfig
from shared.config._layout import circle_points, paired_hexapod_joints
from shared.config._load import config_to_toml, default_layer, load_config
from shared.config._machine import (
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
from shared.config._schema import Spec, describe, frozen_array, param, section
from shared.config._solver import KinematicsSettings

__all__ = [
    "MACHINE_SECTIONS", "WATCHDOG_MIN_PERIODS", "Actuator", "Config", "Cylinder", "DspConfig",
    "Geometry", "HalConfig",
    "KinematicsSettings", "Leg", "Machine", "Platform", "PlantConfig", "Rod", "Spec", "World",
    "circle_points", "config_to_toml", "default_layer", "describe", "frozen_array",
    "load_config", "paired_hexapod_joints", "param", "section",
]
