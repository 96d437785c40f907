"""The simulated plant's departures from the nominal machine: applied, listed, switched off.

The plant's true machine is the nominal one changed by ``[plant.departures]`` (relative to
whatever nominal machine is loaded) with the ``[plant.<section>]`` keys laid over it. The
other departures are what the nominal model lacks: Coulomb friction, the true amplifier's
gain and lag, a disturbance. :func:`plant_departures` lists them all for a run's report;
:func:`nominal_plant` switches them all off (``--plant nominal``), in one place.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from shared.config._bodies import change_payload
from shared.config._hal import Departures, DisturbanceConfig
from shared.config._machine import MACHINE_SECTIONS
from shared.config._schema import flatten, frozen_array, to_plain

# No departure at all: what nominal_plant sets (a factor of 1 leaves a value bit for bit).
NO_DEPARTURES = Departures(payload_extra_fraction=0.0, payload_offset_m=np.zeros(2),
                           damping_factor=1.0, reflected_inertia_factor=1.0)


def _scaled(value: float, factor: float) -> float:
    # 12 significant digits: 1.9 x (2.0 / 1.9) is 2.0, not 1.9999999999999998.
    return value if factor == 1.0 else float(f"{value * factor:.12g}")


def departed_sections(nominal, departures: Departures) -> dict[str, dict[str, Any]]:
    """The plain sections (MACHINE_SECTIONS -> keys) of the nominal machine ``nominal`` (a
    Config or Machine) changed by ``departures``, before any ``[plant.<section>]`` key."""
    out = {name: to_plain(getattr(nominal, name)) for name in MACHINE_SECTIONS}
    d = departures
    if d.payload_extra_fraction != 0.0 or np.any(d.payload_offset_m != 0.0):
        payload_kg = d.payload_share * nominal.platform.mass_kg
        out["platform"].update(change_payload(nominal.platform, payload_kg,
                                              d.payload_extra_fraction, d.payload_offset_m))
    act = out["actuator"]
    act["damping_ns_per_m"] = _scaled(act["damping_ns_per_m"], d.damping_factor)
    act["reflected_inertia_kg"] = _scaled(act["reflected_inertia_kg"],
                                          d.reflected_inertia_factor)
    return out


def plant_departures(config) -> list[tuple[str, Any, Any]]:
    """Every way the simulated plant differs from the nominal model, as (what, nominal, true):
    each machine key whose true value differs (``platform.mass_kg``, 89.0, 96.4), then
    ``plant.coulomb_friction_n`` (nominal 0 N), ``plant.amplifier.force_per_volt_n_per_v``
    (nominal ``hal.scaling``'s), ``plant.amplifier.lag_s`` (nominal 0 s) and
    ``plant.disturbance`` (nominal "off"). Values are plain Python (floats, lists); empty
    for :func:`nominal_plant`'s configuration."""
    rows: list[tuple[str, Any, Any]] = []
    for name in MACHINE_SECTIONS:
        nominal = flatten(to_plain(getattr(config.machine, name)), name)
        true = flatten(to_plain(getattr(config.plant.machine, name)), name)
        rows += [(key, value, true[key]) for key, value in nominal.items()
                 if true[key] != value]
    plant = config.plant
    friction = plant.coulomb_friction_n.tolist()
    if any(friction):
        rows.append(("plant.coulomb_friction_n", [0.0] * len(friction), friction))
    gain, nominal_gain = (plant.amplifier.force_per_volt_n_per_v,
                          config.hal.scaling.force_per_volt_n_per_v)
    if gain != nominal_gain:
        rows.append(("plant.amplifier.force_per_volt_n_per_v", nominal_gain, gain))
    if plant.amplifier.lag_s != 0.0:
        rows.append(("plant.amplifier.lag_s", 0.0, plant.amplifier.lag_s))
    if plant.disturbance.duration_s > 0.0:
        d = plant.disturbance
        rows.append(("plant.disturbance", "off",
                     f"force {d.force_n.tolist()} N, torque {d.torque_nm.tolist()} N m, sine "
                     f"{d.sine_force_n.tolist()} N at {d.sine_frequency_hz:g} Hz, from "
                     f"{d.start_s:g} s for {d.duration_s:g} s"))
    return rows


def nominal_plant(config):
    """``config`` with a plant that is the nominal machine: no departures, no overrides,
    Coulomb friction 0, the amplifier's gain ``hal.scaling``'s and no lag, no disturbance.
    The rest of ``[plant]`` (ADC noise, brakes, injected faults) is kept: those are the
    board's, not the machine's. ``config_to_toml`` of it loads back to it."""
    amplifier = dataclasses.replace(
        config.plant.amplifier, lag_s=0.0,
        force_per_volt_n_per_v=config.hal.scaling.force_per_volt_n_per_v)
    plant = dataclasses.replace(
        config.plant, machine=config.machine, departures=NO_DEPARTURES,
        coulomb_friction_n=frozen_array(np.zeros_like(config.plant.coulomb_friction_n)),
        amplifier=amplifier, disturbance=DisturbanceConfig())
    return dataclasses.replace(config, plant=plant)
