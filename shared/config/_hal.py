"""Configuration of the board (HAL backend) and of the simulated board's plant."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from shared.config._schema import param


@dataclass(frozen=True, eq=False)
class HalConfig:
    """Which board the DSP talks to."""

    board: str = param("sim", "", "backend name: built-in 'sim' or an installed plugin's name")


@dataclass(frozen=True, eq=False)
class PlantConfig:
    """The simulated board's plant: what differs from, or is missing in, the nominal model.

    In the file, ``[plant.platform]``, ``[plant.actuator]``, ... hold overrides of the
    machine's own keys for the plant only; the loader resolves them into ``machine`` (the
    true machine). The keys below are what the nominal model lacks.
    """

    coulomb_friction_n: np.ndarray = param([10.0] * 6, "N", "dry friction of each leg", shape=(6,),
                                           ge=0)
    # The true machine, resolved by the loader from the nominal one and the overrides.
    machine: object = field(default=None, compare=False)


# The default plant's departures from the nominal machine (overrides of machine keys), so
# that the controller's robustness is exercised by default: see configs/default.toml.
DEFAULT_PLANT_OVERRIDES: dict = {}
