"""Rules across sections that keep a configuration from breaking the board.

Checked when the configuration loads, every problem at once; each names its keys, what was
found and what was expected (the board's name is checked by [hal] itself, shared.config._boards):

- the DAC's full scale commands the peak force, nominally and on the plant's amplifier;
- the encoder counters cannot alias between two reads (counts per period at the highest
  speed, with ALIAS_MARGIN, against half the 24-bit range), nominally and on the plant;
- the simulated board's timer counts at least once per period and does not wrap within one;
  its catch-up covers a whole period (else lock-step would drop plant time every write); its
  substeps resolve the disturbance's sine (below half the substep rate).

:func:`nominal_rules` needs the nominal sections (Config._check); :func:`plant_rules` the
plant's true machine too (the loader, once it has resolved it).
"""

from __future__ import annotations

from shared.clock import seconds_to_ns
from shared.errors import Problem
from shared.records import COUNTER_BITS, FULL_SCALE_V, TIMER_BITS

# The unwrap takes the modular difference of two reads, which is the true motion while a leg
# moves less than half the counter's range between them. The rule leaves this factor below
# that at the highest speed, so that a read up to ALIAS_MARGIN periods late still unwraps.
ALIAS_MARGIN = 8
COUNTS_PER_PERIOD_MAX = (1 << (COUNTER_BITS - 1)) // ALIAS_MARGIN      # 2^20 = 1048576
# The timer's difference of two reads a period apart is unambiguous below half its range.
TIMER_TICKS_PER_PERIOD_MAX = 1 << (TIMER_BITS - 1)                     # 2^17 = 131072


def nominal_rules(config) -> list[Problem]:
    """The rules of the nominal machine, the board's scaling and the servo period."""
    return [*_dac_problems("hal.scaling.force_per_volt_n_per_v", "actuator.force_peak_n",
                           config.hal.scaling.force_per_volt_n_per_v,
                           config.actuator.force_peak_n),
            *_encoder_problems("", config.actuator, config),
            *(_sim_problems(config) if config.hal.board == "sim" else [])]


def plant_rules(config, plant) -> list[Problem]:
    """The same rules for the plant's true machine ``plant`` and amplifier, where they differ
    from the nominal ones (else the nominal rule has said it)."""
    problems: list[Problem] = []
    nominal = (config.hal.scaling.force_per_volt_n_per_v, config.actuator.force_peak_n)
    true_gain = config.plant.amplifier.force_per_volt_n_per_v
    if (true_gain, plant.actuator.force_peak_n) != nominal:
        peak_key = ("plant.actuator.force_peak_n"
                    if plant.actuator.force_peak_n != config.actuator.force_peak_n
                    else "actuator.force_peak_n")
        problems += _dac_problems("plant.amplifier.force_per_volt_n_per_v", peak_key,
                                  true_gain, plant.actuator.force_peak_n)
    if ((plant.actuator.metres_per_count, _highest_speed(plant.actuator, config))
            != (config.actuator.metres_per_count, _highest_speed(config.actuator, config))):
        problems += _encoder_problems("plant.", plant.actuator, config)
    return problems


def _dac_problems(gain_key: str, peak_key: str, gain: float, peak: float) -> list[Problem]:
    full_scale_n = gain * FULL_SCALE_V
    if full_scale_n >= peak:
        return []
    return [Problem(f"{gain_key}, {peak_key}",
                    f"{gain:g} N/V x {FULL_SCALE_V:g} V = {full_scale_n:g} N at the DAC's full "
                    f"scale, below the peak force {peak:g} N",
                    f"a full scale that commands the peak force: {gain_key.rsplit('.', 1)[1]} "
                    f">= {peak:g} N / {FULL_SCALE_V:g} V = {peak / FULL_SCALE_V:g} N/V")]


def _highest_speed(actuator, config) -> float:
    """The highest leg speed the encoder must follow, m/s: the actuator's or the encoder's
    configured bound, whichever is higher."""
    return max(actuator.speed_max_mps, config.hal.encoder.max_speed_mps)


def _encoder_problems(prefix: str, actuator, config) -> list[Problem]:
    speed_mps = _highest_speed(actuator, config)
    period_s = config.dsp.period_ns * 1e-9
    counts = speed_mps * period_s / actuator.metres_per_count
    if counts <= COUNTS_PER_PERIOD_MAX:
        return []
    keys = (f"{prefix}actuator.speed_max_mps, hal.encoder.max_speed_mps, dsp.period_ns, "
            f"{prefix}actuator.lead_m, {prefix}actuator.encoder_counts_per_rev")
    return [Problem(keys,
                    f"{counts:.6g} counts per servo period at {speed_mps:g} m/s "
                    f"({actuator.metres_per_count:.4g} m per count, {period_s:g} s)",
                    f"at most {COUNTS_PER_PERIOD_MAX} counts per period (half the "
                    f"{COUNTER_BITS}-bit counter's range / {ALIAS_MARGIN}, so that a read up to "
                    f"{ALIAS_MARGIN} periods late still unwraps)")]


def _sim_problems(config) -> list[Problem]:
    sim, period_ns = config.hal.sim, config.dsp.period_ns
    problems = []
    if seconds_to_ns(sim.max_catchup_s) < period_ns:
        problems.append(Problem("hal.sim.max_catchup_s, dsp.period_ns",
                                f"{sim.max_catchup_s:g} s, shorter than the {period_ns} ns period",
                                f"at least one servo period, {period_ns * 1e-9:g} s (lock-step "
                                "advances the plant one period per write)"))
    d = config.plant.disturbance
    if d.sine_force_n.any() and d.sine_frequency_hz * sim.timestep_s >= 0.5:
        problems.append(Problem("plant.disturbance.sine_frequency_hz, hal.sim.timestep_s",
                                f"{d.sine_frequency_hz:g} Hz with substeps of {sim.timestep_s:g} s",
                                "a sine below half the substep rate, "
                                f"< {0.5 / sim.timestep_s:g} Hz (else the plant aliases it)"))
    return problems + _timer_problems(sim.timer_hz, period_ns)


def _timer_problems(hz: int, period_ns: int) -> list[Problem]:
    ticks = hz * period_ns / 1e9
    if 1.0 <= ticks < TIMER_TICKS_PER_PERIOD_MAX:
        return []
    return [Problem("hal.sim.timer_hz, dsp.period_ns",
                    f"{ticks:.6g} ticks of the {TIMER_BITS}-bit timer per {period_ns} ns period",
                    f"at least 1 tick per period and fewer than {TIMER_TICKS_PER_PERIOD_MAX} "
                    f"(half the timer's range): timer_hz from {1e9 / period_ns:.6g} to below "
                    f"{TIMER_TICKS_PER_PERIOD_MAX * 1e9 / period_ns:.6g} Hz")]
