"""Configuration of the board (HAL backend) and of the simulated board's plant.

``[hal.*]`` holds what any board needs (backend name, scaling, watchdog, homing) and the
simulated board's numerical settings (``[hal.sim]``); ``[plant.*]`` holds the physical truth
the simulated board simulates: overrides of the machine's own keys plus what the nominal model
lacks (friction, amplifier, encoder power-up, ADC noise, disturbances, faults).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from shared.config._bodies import payload_platform
from shared.config._machine import MACHINE_SECTIONS
from shared.config._schema import param, section

# ---- [hal] -------------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class ScalingConfig:
    """Device-logic scaling above the raw port (the same for every board)."""

    # Amplifiers in force (torque) mode, +-10 V = +-peak force (720 N / 10 V).
    force_per_volt_n_per_v: float = param(72.0, "N/V", "leg force commanded per DAC volt", gt=0)
    # Current monitor of a 200 W drive: +-10 V = +-8 A.
    current_per_volt_a_per_v: float = param(0.8, "A/V", "motor current per ADC monitor volt",
                                            gt=0)


@dataclass(frozen=True, eq=False)
class WatchdogConfig:
    """The board's DAC watchdog: outputs forced to 0 V when not refreshed in time."""

    # 5 periods of the default [dsp] period_ns; the loader refuses less than 2 periods.
    timeout_s: float = param(0.005, "s", "DACs go to 0 V this long after the last write "
                             "(>= 2 x dsp.period_ns)", gt=0, le=1.0)


@dataclass(frozen=True, eq=False)
class EncoderConfig:
    """Plausibility of the unwrapped counts (an encoder jump shows as a fault bit)."""

    max_speed_mps: float = param(1.5, "m/s", "a count change faster than this is a fault", gt=0)


@dataclass(frozen=True, eq=False)
class HomingConfig:
    """Where the zero offsets of the counters come from."""

    reference_pose: np.ndarray = param([0.0] * 6, "m, rad",
                                       "pose of the machine when the board is configured",
                                       shape=(6,))


@dataclass(frozen=True, eq=False)
class SimConfig:
    """Numerical settings of the simulated board (not physics: see [plant]). Its timing,
    lock-step or real time, is the runner's choice (hal.create_board), not a setting."""

    timestep_s: float = param(0.0005, "s", "longest plant substep", gt=0, le=0.0005)
    integrator: str = param("euler", "", "MuJoCo integrator",
                            choices=("euler", "implicitfast", "rk4"))
    max_catchup_s: float = param(0.2, "s", "longest plant time one call simulates (realtime: "
                                 "a gap; lockstep: a period); the rest is skipped",
                                 gt=0, le=10.0)
    closure_timeconst_steps: float = param(2.0, "steps", "loop-closure solref time constant",
                                           ge=2.0)
    closure_impedance: float = param(0.999, "", "loop-closure solimp d0 = dwidth", gt=0, lt=1)
    initial_pose: np.ndarray = param([0.0] * 6, "m, rad", "plant pose at power-up", shape=(6,))
    timer_hz: int = param(1_000_000, "Hz", "rate of the 18-bit board timer", gt=0)
    seed: int = param(1, "", "seed of the power-up counts and the ADC noise", ge=0)


@dataclass(frozen=True, eq=False)
class HalConfig:
    """Which board the DSP talks to, and how its raw values are scaled."""

    board: str = param("sim", "", "backend name: built-in 'sim' or an installed plugin's name")
    address: str = param("", "", "where the backend finds its board: a device path, host:port, "
                         "...; '' for the backend's default")
    scaling: ScalingConfig = section(ScalingConfig, "force/volt/current scaling")
    watchdog: WatchdogConfig = section(WatchdogConfig, "DAC watchdog")
    encoder: EncoderConfig = section(EncoderConfig, "encoder plausibility")
    homing: HomingConfig = section(HomingConfig, "zero offsets of the counters")
    sim: SimConfig = section(SimConfig, "simulated board (numerics)")


# ---- [plant] -----------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class AmplifierConfig:
    """The servo amplifiers of the simulated board (true values)."""

    force_per_volt_n_per_v: float = param(72.0, "N/V", "true force per DAC volt", gt=0)
    lag_s: float = param(0.0, "s", "first-order lag of the force (0: none)", ge=0)
    force_per_amp_n_per_a: float = param(160.0, "N/A", "leg force per motor ampere (monitor)",
                                         gt=0)
    # Vertical-load servos carry a holding brake: it grips while the drive is not enabled.
    brake_force_n: float = param(2000.0, "N", "dry friction of an engaged motor brake (0: none)",
                                 ge=0)


@dataclass(frozen=True, eq=False)
class AdcConfig:
    """The simulated ADC inputs."""

    noise_rms_v: float = param(0.005, "V", "white noise on every ADC input (1 LSB = 4.9 mV)",
                               ge=0)


@dataclass(frozen=True, eq=False)
class DisturbanceConfig:
    """An external wrench on the platform at its COM (base axes): a step plus a sine, on
    from ``start_s`` for ``duration_s`` of plant time (duration 0: never). Scheduled like
    the injected faults: it starts at the first read or write at or after ``start_s``, and
    its sine's phase counts from there. The one disturbance section: a load the controller
    must reject is part of the plant's world, not a fault of the board."""

    force_n: np.ndarray = param([0.0] * 3, "N", "constant force", shape=(3,))
    torque_nm: np.ndarray = param([0.0] * 3, "N m", "constant torque", shape=(3,))
    sine_force_n: np.ndarray = param([0.0] * 3, "N", "amplitude of a sinusoidal force",
                                     shape=(3,))
    sine_frequency_hz: float = param(1.0, "Hz", ge=0)
    start_s: float = param(0.0, "s", "plant time it starts", ge=0)
    duration_s: float = param(0.0, "s", "how long it lasts (0: never on)", ge=0)


@dataclass(frozen=True, eq=False)
class EncoderJumpFault:
    """Counter of ``leg`` jumps by ``counts`` at ``at_s`` (lost or spurious pulses)."""

    enabled: bool = param(False, "", "inject it")
    leg: int = param(1, "", "leg 1..6", ge=1, le=6)
    counts: int = param(1000, "counts", "size of the jump")
    at_s: float = param(0.0, "s", "plant time", ge=0)


@dataclass(frozen=True, eq=False)
class EncoderFreezeFault:
    """Counter of ``leg`` stops counting from ``at_s`` (cable off)."""

    enabled: bool = param(False, "", "inject it")
    leg: int = param(1, "", "leg 1..6", ge=1, le=6)
    at_s: float = param(0.0, "s", "plant time", ge=0)


@dataclass(frozen=True, eq=False)
class DacStuckFault:
    """DAC ``channel`` holds ``volts`` from ``at_s``, whatever is written (watchdog too)."""

    enabled: bool = param(False, "", "inject it")
    channel: int = param(0, "", "DAC channel 0..7", ge=0, le=7)
    volts: float = param(0.0, "V", "the stuck output", ge=-10, le=10)
    at_s: float = param(0.0, "s", "plant time", ge=0)


@dataclass(frozen=True, eq=False)
class AmplifierFault:
    """Amplifier of ``leg`` trips at ``at_s``: no force, fault input set, until reset."""

    enabled: bool = param(False, "", "inject it")
    leg: int = param(1, "", "leg 1..6", ge=1, le=6)
    at_s: float = param(0.0, "s", "plant time", ge=0)


@dataclass(frozen=True, eq=False)
class FaultsConfig:
    """Faults the simulated board injects through its normal data path (plant time)."""

    encoder_jump: EncoderJumpFault = section(EncoderJumpFault)
    encoder_freeze: EncoderFreezeFault = section(EncoderFreezeFault)
    dac_stuck: DacStuckFault = section(DacStuckFault)
    amplifier: AmplifierFault = section(AmplifierFault)


@dataclass(frozen=True, eq=False)
class PlantConfig:
    """The simulated board's plant: what differs from, or is missing in, the nominal model.

    In the file, ``[plant.platform]``, ``[plant.actuator]``, ... hold overrides of the
    machine's own keys for the plant only; the loader resolves them into ``machine`` (the
    true machine). The keys below are what the nominal model lacks.
    """

    # Tables the loader takes before building this section (overrides of the machine).
    EXTRA_KEYS = MACHINE_SECTIONS

    coulomb_friction_n: np.ndarray = param([10.0] * 6, "N", "dry friction of each leg", shape=(6,),
                                           ge=0)
    amplifier: AmplifierConfig = section(AmplifierConfig, "servo amplifiers")
    adc: AdcConfig = section(AdcConfig, "ADC inputs")
    disturbance: DisturbanceConfig = section(DisturbanceConfig, "external wrench on the platform")
    faults: FaultsConfig = section(FaultsConfig, "injected faults")
    # The true machine, resolved by the loader from the nominal one and the overrides.
    machine: object = field(default=None, compare=False)


# The default plant's departures from the nominal machine (overrides of machine keys), so
# that the controller's robustness is exercised by default (see configs/default.toml):
# payload 74 -> 81.4 kg (+10 %) placed 10 mm off-centre in x (platform 96.4 kg, COM and
# inertia to match); ball-screw viscous friction 100 instead of 80 N s/m; reflected inertia
# 2.0 instead of 1.9 kg. Coulomb friction (10 N per leg, above) is absent from the nominal
# model altogether.
DEFAULT_PLANT_OVERRIDES: dict = {
    "platform": payload_platform(81.4, (0.010, 0.0)),
    "actuator": {"damping_ns_per_m": 100.0, "reflected_inertia_kg": 2.0},
}
