"""The simulated board's devices between its registers and the plant: DAC pins, servo
amplifiers, encoder counters, ADC inputs, each a small state machine over (6,) or (8,) arrays,
and ``SimDevices``, the set of them that the port drives and the fault injector acts on."""

from __future__ import annotations

import math

import numpy as np

from hal._port import (
    COUNTER_BITS,
    N_ADC,
    N_DAC,
    N_LEGS,
    codes_to_volts_into,
    volts_to_code,
    volts_to_codes_into,
)

_BITS = 1 << np.arange(N_LEGS)
ALL_ON = (1 << N_LEGS) - 1


def mask_to_bool(mask: int, out: np.ndarray) -> np.ndarray:
    """Bit mask -> (6,) bool, written into ``out``."""
    np.not_equal(np.bitwise_and(mask, _BITS), 0, out=out)
    return out


class DacPins:
    """The eight DAC outputs as the pins carry them: the codes last written, except on a
    stuck channel, which holds its own code whatever is written (the watchdog's zeroing
    included)."""

    def __init__(self):
        self.written = np.zeros(N_DAC, dtype=np.int64)   # the DAC registers
        self.out = np.zeros(N_DAC, dtype=np.int64)       # what the pins carry
        self.volts = np.zeros(N_DAC)                     # the same, V
        self.stuck = np.zeros(N_DAC, dtype=bool)
        self.stuck_codes = np.zeros(N_DAC, dtype=np.int64)

    def stick(self, channel: int, volts: float) -> None:
        """DAC ``channel`` holds ``volts`` (rounded to its code) from the next ``update``."""
        self.stuck[channel] = True
        self.stuck_codes[channel] = volts_to_code(volts)

    def update(self) -> np.ndarray:
        """Registers -> pins; returns the pins' volts (8,)."""
        out = self.out
        out[:] = self.written
        np.copyto(out, self.stuck_codes, where=self.stuck)
        return codes_to_volts_into(out, self.volts)


class Amplifiers:
    """Six servo amplifiers in force mode: DAC volts -> leg force.

    force = gain * volts, saturated at +-peak; zero when disabled or tripped; optionally
    through a first-order lag of time constant ``lag_s`` (exact discretisation per substep).
    A trip (fault) removes the force at once and latches until ``reset``.
    """

    def __init__(self, gain_n_per_v: float, peak_n: float, lag_s: float):
        self.gain = float(gain_n_per_v)
        self.peak = float(peak_n)
        self.lag_s = float(lag_s)
        self.volts = np.zeros(N_LEGS)
        self.target_n = np.zeros(N_LEGS)
        self.force_n = np.zeros(N_LEGS)     # what acts on the slides now
        self.enabled = 0                    # enable inputs as driven (bit mask)
        self.fault = 0                      # latched trips (bit mask)
        self.active_mask = 0                # enabled and not tripped
        self.active = np.zeros(N_LEGS, dtype=bool)
        self._alpha_h = -1.0
        self._alpha = 1.0

    def command(self, volts: np.ndarray, enable_mask: int) -> None:
        """New inputs from the DACs (6,) V and the enable lines (bit mask)."""
        self.volts[:] = volts
        self.enabled = enable_mask
        active = enable_mask & ~self.fault
        if active != self.active_mask:
            self.active_mask = active
            mask_to_bool(active, self.active)
        t = self.target_n
        np.multiply(volts, self.gain, out=t)
        np.minimum(t, self.peak, out=t)
        np.maximum(t, -self.peak, out=t)
        if active != ALL_ON:
            t *= self.active
        if self.lag_s == 0.0:
            self.force_n[:] = t
        elif active != ALL_ON:
            self.force_n *= self.active  # a disabled drive has no torque at once

    def advance(self, h_s: float) -> None:
        """Let the lag act for one substep of ``h_s`` seconds."""
        if h_s != self._alpha_h:
            self._alpha_h, self._alpha = h_s, 1.0 - math.exp(-h_s / self.lag_s)
        self.force_n += self._alpha * (self.target_n - self.force_n)

    def trip(self, leg: int) -> None:
        """Amplifier of leg index ``leg`` (0..5) faults."""
        self.fault |= 1 << leg
        self.command(self.volts.copy(), self.enabled)

    def reset(self) -> None:
        self.fault = 0
        self.command(np.zeros(N_LEGS), 0)


class Encoders:
    """Six incremental encoders on 24-bit counters.

    count = floor(l / metres_per_count) + offset (mod 2^24), offset chosen so that the
    counters show ``powerup_counts`` at the power-up lengths (an arbitrary count, as on a
    real board); injected jumps add to it; a frozen counter holds its last value.
    """

    def __init__(self, metres_per_count: float, lengths_m: np.ndarray, powerup_counts):
        self.counts_per_metre = 1.0 / float(metres_per_count)
        self.mask = (1 << COUNTER_BITS) - 1
        self.offset = np.asarray(powerup_counts, np.int64) - self._whole(lengths_m)
        self.counting = np.ones(N_LEGS, dtype=bool)      # False: the counter is frozen
        self.value = np.zeros(N_LEGS, dtype=np.int64)
        self._fresh = np.zeros(N_LEGS, dtype=np.int64)
        self._x = np.zeros(N_LEGS)
        self.sample(lengths_m, self.value)

    def _whole(self, lengths_m: np.ndarray) -> np.ndarray:
        return np.floor(np.asarray(lengths_m) * self.counts_per_metre).astype(np.int64)

    def sample(self, lengths_m: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Counter values (6,) int64 at true lengths ``lengths_m`` into ``out``."""
        fresh, x = self._fresh, self._x
        np.multiply(lengths_m, self.counts_per_metre, out=x)
        np.floor(x, out=x)
        fresh[:] = x
        fresh += self.offset
        np.bitwise_and(fresh, self.mask, out=fresh)
        np.copyto(self.value, fresh, where=self.counting)
        out[:] = self.value
        return out

    def preset(self, lengths_m: np.ndarray, counts: np.ndarray) -> None:
        """Load the counters: they show ``counts`` (6,) at the true lengths ``lengths_m``."""
        self.offset[:] = np.asarray(counts, np.int64) - self._whole(lengths_m)
        self.value[:] = np.bitwise_and(counts, self.mask)

    def jump(self, leg: int, counts: int) -> None:
        self.offset[leg] += int(counts)

    def freeze(self, leg: int) -> None:
        self.counting[leg] = False


class Adc:
    """Sixteen 12-bit inputs: 0..5 the drives' current monitors, 6..15 spare (0 V), each
    with white noise of ``noise_rms_v``; codes rounded and clipped like a converter."""

    def __init__(self, volts_per_amp: float, amps_per_newton: float, noise_rms_v: float,
                 rng: np.random.Generator):
        self.volts_per_newton = float(volts_per_amp) * float(amps_per_newton)
        self.noise_rms_v = float(noise_rms_v)
        self.rng = rng
        self._v = np.zeros(N_ADC)
        self._f = np.zeros(N_LEGS)

    def sample(self, force_n: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Codes (16,) int64 into ``out`` for the drives' present forces (6,), N."""
        v = self._v
        if self.noise_rms_v > 0.0:
            self.rng.standard_normal(out=v)
            v *= self.noise_rms_v
        else:
            v[:] = 0.0
        np.multiply(force_n, self.volts_per_newton, out=self._f)
        v[:N_LEGS] += self._f
        return volts_to_codes_into(v, out, v)


class SimDevices:
    """The hardware behind the simulated board's registers, built by ``SimPort.open``:
    ``plant`` (the true machine), ``dacs``, ``amplifiers``, ``encoders``, ``adc``, and the
    amplifier-enable lines as driven (``enable``, bit mask). ``drive`` propagates the DAC
    registers and the enables to the pins, the amplifiers and the holding brakes."""

    def __init__(self, plant, dacs: DacPins, amplifiers: Amplifiers, encoders: Encoders,
                 adc: Adc):
        self.plant = plant
        self.dacs = dacs
        self.amplifiers = amplifiers
        self.encoders = encoders
        self.adc = adc
        self.enable = 0
        self._brakes_released = -1     # unknown: set on the first drive

    def drive(self) -> None:
        volts = self.dacs.update()
        amps = self.amplifiers
        amps.command(volts[:N_LEGS], self.enable)
        if amps.active_mask != self._brakes_released:     # brakes grip unless driven
            self._brakes_released = amps.active_mask
            self.plant.set_brakes(~amps.active)

    def outputs_off(self) -> None:
        """0 V in every DAC register and no enable (a bite, a reset, close); then drive."""
        self.dacs.written[:] = 0
        self.enable = 0
        self.drive()
