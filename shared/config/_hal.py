"""Configuration of the board (HAL backend) and of the simulated board's plant.

``[hal.*]`` holds what any board needs (backend name, scaling, watchdog, homing) and the
simulated board's numerical settings (``[hal.sim]``); ``[plant.*]`` holds the physical truth
the simulated board simulates: overrides of the machine's own keys plus what the nominal model
lacks (friction, amplifier, encoder power-up, ADC noise, disturbances, faults).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from shared.config._boards import board_problems
from shared.config._bodies import PAYLOAD_SHAPE
from shared.config._machine import MACHINE_SECTIONS
from shared.config._schema import param, section
from shared.errors import Problem

# ---- [hal] -------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class ScalingConfig:
    """Device-logic scaling above the raw port (the same for every board)."""

    # Amplifiers in force (torque) mode, +-10 V = +-peak force (720 N / 10 V).
    force_per_volt_n_per_v: float = param(72.0, "N/V", "leg force commanded per DAC volt", gt=0,
                                          le=1e6)
    # Current monitor of a 200 W drive: +-10 V = +-8 A.
    current_per_volt_a_per_v: float = param(0.8, "A/V", "motor current per ADC monitor volt",
                                            gt=0, le=1e3)


@dataclass(frozen=True, eq=False)
class WatchdogConfig:
    """The board's DAC watchdog: outputs forced to 0 V when not refreshed in time."""

    # 50 periods of the default [dsp] period_ns (the loader refuses less than 2), chosen
    # against the host gaps measured on the shared development VMs (docs/servo.md, "Timing
    # and the overrun policy"): stalls of 5-42 ms happen every few seconds there, and each
    # one longer than the watchdog would cut the amplifiers of a moving platform (FAULT).
    # The price: a loop that has really died keeps its last force for up to 50 ms; with the
    # last command held the platform moved 0.79 mm in a 40 ms gap at 18.75 mm/s (it goes on
    # at its speed: v x 50 ms). On a real-time host set it to a few periods.
    timeout_s: float = param(0.05, "s", "DACs go to 0 V this long after the last write "
                             "(>= 2 x dsp.period_ns)", gt=0, le=1.0)


@dataclass(frozen=True, eq=False)
class EncoderConfig:
    """Plausibility of the unwrapped counts (an encoder jump shows as a fault bit)."""

    max_speed_mps: float = param(1.5, "m/s", "a count change faster than this is a fault",
                                  gt=0, le=100.0)


@dataclass(frozen=True, eq=False)
class HomingConfig:
    """Where the zero offsets of the counters come from."""

    reference_pose: np.ndarray = param([0.0] * 6, "m, rad",
                                       "pose of the machine when the board is configured",
                                       shape=(6,), ge=-10, le=10)


@dataclass(frozen=True, eq=False)
class SimConfig:
    """Numerical settings of the simulated board (not physics: see [plant]). Its timing,
    lock-step or real time, is the runner's choice (hal.create_board), not a setting."""

    # At least 1 us: the plant rounds it to whole ns (a zero step would never advance).
    timestep_s: float = param(0.0005, "s", "longest plant substep", ge=1e-6, le=0.0005)
    integrator: str = param("euler", "", "MuJoCo integrator",
                            choices=("euler", "implicitfast", "rk4"))
    max_catchup_s: float = param(0.2, "s", "longest plant time one call simulates (realtime: "
                                 "a gap; lockstep: a period); the rest is skipped",
                                 gt=0, le=10.0)
    closure_timeconst_steps: float = param(2.0, "steps", "loop-closure solref time constant",
                                           ge=2.0, le=1e4)
    closure_impedance: float = param(0.999, "", "loop-closure solimp d0 = dwidth", gt=0, lt=1)
    # Where the plant powers up is derived from where the board is told it stands (one
    # definition): a difference is stated as what it is, a homing error, never by accident.
    power_up_offset: np.ndarray = param([0.0] * 6, "m, rad", "the plant powers up at "
                                        "hal.homing.reference_pose plus this (a homing "
                                        "error; 0: where the board assumes)", shape=(6,),
                                        ge=-10, le=10)
    timer_hz: int = param(1_000_000, "Hz", "rate of the 18-bit board timer", gt=0,
                          le=1_000_000_000)
    # Any non-negative integer seeds numpy's generator; an int64 can be logged with a run.
    seed: int = param(1, "", "seed of the power-up counts and the ADC noise", ge=0,
                      le=2 ** 63 - 1)


@dataclass(frozen=True, eq=False)
class HalConfig:
    """Which board the DSP talks to, and how its raw values are scaled."""

    board: str = param("sim", "", "backend: built-in 'sim' or 'loopback', an installed "
                       "plugin's name, or 'package.module:Class'")
    address: str = param("", "", "where the backend finds its board: a device path, host:port, "
                         "...; '' for the backend's default")
    scaling: ScalingConfig = section(ScalingConfig, "force/volt/current scaling")
    watchdog: WatchdogConfig = section(WatchdogConfig, "DAC watchdog")
    encoder: EncoderConfig = section(EncoderConfig, "encoder plausibility")
    homing: HomingConfig = section(HomingConfig, "zero offsets of the counters")
    sim: SimConfig = section(SimConfig, "simulated board (numerics)")
    pause_on_steal: bool = param(True, "", "an emulated board (sim, loopback): the part of "
                                 "a DSP gap that the VM's host stole from its CPU does not "
                                 "pass for the emulated machine (no watchdog bite, no plant "
                                 "motion, no setpoint dropped; counted as a host pause); a "
                                 "real board never pauses")

    @property
    def sim_power_up_pose(self) -> np.ndarray:
        """The simulated plant's pose at power-up (6,), m and rad: the reference pose plus
        ``sim.power_up_offset``, component by component."""
        return self.homing.reference_pose + self.sim.power_up_offset

    def _check(self) -> list[Problem]:
        return board_problems(self.board, "board")


# ---- [plant] -----------------------------------------------------------------------------

# Plant times become int64 nanoseconds: 1e7 s (116 days) is 1e16 ns, far inside.
PLANT_TIME_MAX_S = 1e7


@dataclass(frozen=True, eq=False)
class AmplifierConfig:
    """The servo amplifiers of the simulated board (true values)."""

    force_per_volt_n_per_v: float = param(72.0, "N/V", "true force per DAC volt", gt=0,
                                          le=1e6)
    lag_s: float = param(0.0, "s", "first-order lag of the force (0: none)", ge=0,
                          le=10.0)
    force_per_amp_n_per_a: float = param(160.0, "N/A", "leg force per motor ampere (monitor)",
                                         gt=0, le=1e6)
    # Vertical-load servos carry a holding brake: it grips while the drive is not enabled.
    brake_force_n: float = param(2000.0, "N", "dry friction of an engaged motor brake (0: none)",
                                 ge=0, le=1e7)


@dataclass(frozen=True, eq=False)
class AdcConfig:
    """The simulated ADC inputs."""

    noise_rms_v: float = param(0.005, "V", "white noise on every ADC input (1 LSB = 4.9 mV)",
                               ge=0, le=10.0)


@dataclass(frozen=True, eq=False)
class DisturbanceConfig:
    """An external wrench on the platform at its COM (base axes): a step plus a sine, on
    from ``start_s`` for ``duration_s`` of plant time (duration 0: never). Scheduled like
    the injected faults: it starts at the first read or write at or after ``start_s``, and
    its sine's phase counts from there. The one disturbance section: a load the controller
    must reject is part of the plant's world, not a fault of the board."""

    force_n: np.ndarray = param([0.0] * 3, "N", "constant force", shape=(3,), ge=-1e7, le=1e7)
    torque_nm: np.ndarray = param([0.0] * 3, "N m", "constant torque", shape=(3,), ge=-1e7,
                                  le=1e7)
    sine_force_n: np.ndarray = param([0.0] * 3, "N", "amplitude of a sinusoidal force",
                                     shape=(3,), ge=-1e7, le=1e7)
    sine_frequency_hz: float = param(1.0, "Hz", ge=0, le=1e4)
    start_s: float = param(0.0, "s", "plant time it starts", ge=0, le=PLANT_TIME_MAX_S)
    duration_s: float = param(0.0, "s", "how long it lasts (0: never on)", ge=0,
                              le=PLANT_TIME_MAX_S)


@dataclass(frozen=True, eq=False)
class EncoderJumpFault:
    """Counter of ``leg`` jumps by ``counts`` at ``at_s`` (lost or spurious pulses)."""

    enabled: bool = param(False, "", "inject it")
    leg: int = param(1, "", "leg 1..6", ge=1, le=6)
    # A jump of half the 24-bit range or more would unwrap as a jump the other way.
    counts: int = param(1000, "counts", "size of the jump", ge=-(2 ** 23 - 1), le=2 ** 23 - 1)
    at_s: float = param(0.0, "s", "plant time", ge=0, le=PLANT_TIME_MAX_S)


@dataclass(frozen=True, eq=False)
class EncoderFreezeFault:
    """Counter of ``leg`` stops counting from ``at_s`` (cable off)."""

    enabled: bool = param(False, "", "inject it")
    leg: int = param(1, "", "leg 1..6", ge=1, le=6)
    at_s: float = param(0.0, "s", "plant time", ge=0, le=PLANT_TIME_MAX_S)


@dataclass(frozen=True, eq=False)
class DacStuckFault:
    """DAC ``channel`` holds ``volts`` from ``at_s``, whatever is written (watchdog too)."""

    enabled: bool = param(False, "", "inject it")
    channel: int = param(0, "", "DAC channel 0..7", ge=0, le=7)
    volts: float = param(0.0, "V", "the stuck output", ge=-10, le=10)
    at_s: float = param(0.0, "s", "plant time", ge=0, le=PLANT_TIME_MAX_S)


@dataclass(frozen=True, eq=False)
class AmplifierFault:
    """Amplifier of ``leg`` trips at ``at_s``: no force, fault input set, until reset."""

    enabled: bool = param(False, "", "inject it")
    leg: int = param(1, "", "leg 1..6", ge=1, le=6)
    at_s: float = param(0.0, "s", "plant time", ge=0, le=PLANT_TIME_MAX_S)


@dataclass(frozen=True, eq=False)
class FaultsConfig:
    """Faults the simulated board injects through its normal data path (plant time)."""

    encoder_jump: EncoderJumpFault = section(EncoderJumpFault)
    encoder_freeze: EncoderFreezeFault = section(EncoderFreezeFault)
    dac_stuck: DacStuckFault = section(DacStuckFault)
    amplifier: AmplifierFault = section(AmplifierFault)


@dataclass(frozen=True, eq=False)
class Departures:
    """How the plant departs from whatever nominal machine is loaded (so that the controller's
    robustness is exercised by default): the payload heavier and off-centre, other damping
    and reflected inertia. ``[plant.<section>]`` keys, where given, win over these; the
    defaults make the paper's payload 74 -> 81.4 kg (+10 %), 10 mm off-centre in x (platform
    89 -> 96.4 kg), damping 80 -> 100 N s/m, reflected inertia 1.9 -> 2.0 kg."""

    # A share, not a mass, so that it fits any platform: 74 of the default's 89 kg.
    payload_share: float = param(74.0 / 89.0, "", "the share of platform.mass_kg that is "
                                 f"payload, modelled as {PAYLOAD_SHAPE}", ge=0, le=1)
    payload_extra_fraction: float = param(0.10, "", "the plant's payload is (1 + this) x "
                                          "the nominal one", ge=-1, le=10)
    payload_offset_m: np.ndarray = param([0.010, 0.0], "m", "the plant's payload centre this "
                                         "far off the nominal one (x, y, platform axes)",
                                         shape=(2,), ge=-10, le=10)
    damping_factor: float = param(1.25, "", "true actuator damping = this x "
                                  "actuator.damping_ns_per_m", ge=0, le=100)
    reflected_inertia_factor: float = param(2.0 / 1.9, "", "true reflected inertia = this x "
                                            "actuator.reflected_inertia_kg", ge=0, le=100)


@dataclass(frozen=True, eq=False)
class PlantConfig:
    """The simulated board's plant: what differs from, or is missing in, the nominal model.

    In the file, ``[plant.platform]``, ``[plant.actuator]``, ... hold overrides of the
    machine's own keys for the plant only; the loader resolves them into ``machine`` (the
    true machine) over the nominal one changed by ``departures``. The other keys are what
    the nominal model lacks.
    """

    # Tables the loader takes before building this section (overrides of the machine).
    EXTRA_KEYS = MACHINE_SECTIONS

    coulomb_friction_n: np.ndarray = param([10.0] * 6, "N", "dry friction of each leg", shape=(6,),
                                           ge=0, le=1e6)
    departures: Departures = section(Departures, "departures from the nominal machine")
    amplifier: AmplifierConfig = section(AmplifierConfig, "servo amplifiers")
    adc: AdcConfig = section(AdcConfig, "ADC inputs")
    disturbance: DisturbanceConfig = section(DisturbanceConfig, "external wrench on the platform")
    faults: FaultsConfig = section(FaultsConfig, "injected faults")
    # The true machine, resolved by the loader from the nominal one and the overrides.
    machine: object = field(default=None, compare=False)
