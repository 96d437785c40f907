"""Device logic written once above the raw port: encoder unwrap, DAC and ADC scaling.

Pure arithmetic on preallocated arrays; no clock, no I/O, nothing raises on the 1 ms path.
"""

from __future__ import annotations

import numpy as np

from hal._port import (
    CODE_MAX,
    CODE_MIN,
    COUNTER_BITS,
    VOLTS_PER_CODE,
    codes_to_volts_into,
    volts_to_codes_into,
)


class EncoderUnwrap:
    """Wide leg positions from narrow (24-bit) hardware counters, as LinuxCNC's encoder.c.

    Invariant, after every ``update``: ``wide ≡ raw (mod 2^24)``, and ``wide`` changed by the
    sign-extended modular difference of ``raw``, which is the true motion as long as a leg
    moves less than 2^23 counts (17 m at 2.08 um/count) between two updates.
    Position = (wide - zero_offset) * metres_per_count; the zero offset (in counts, not an
    integer) comes from homing or a known reference pose.
    """

    def __init__(self, n: int, metres_per_count: float, bits: int = COUNTER_BITS):
        self.modulus = 1 << bits
        self.half = 1 << (bits - 1)
        self.metres_per_count = float(metres_per_count)
        self.last_raw = np.zeros(n, dtype=np.int64)
        self.wide = np.zeros(n, dtype=np.int64)
        self.delta = np.zeros(n, dtype=np.int64)
        self.zero_offset = np.zeros(n)

    def start(self, raw: np.ndarray) -> None:
        """Take the first reading: the wide count starts at the raw one."""
        self.last_raw[:] = raw
        self.wide[:] = raw
        self.delta[:] = 0

    def update(self, raw: np.ndarray) -> np.ndarray:
        """Accumulate one reading; returns the per-counter change ``delta`` (counts)."""
        d = self.delta
        np.subtract(raw, self.last_raw, out=d)
        d += self.half                  # sign-extend the modular difference:
        np.remainder(d, self.modulus, out=d)   # (raw - last + half) mod 2^bits - half
        d -= self.half
        self.wide += d
        self.last_raw[:] = raw
        return d

    def set_position(self, position_m: np.ndarray) -> None:
        """Zero offsets such that the present wide counts mean ``position_m`` (6,), m."""
        self.zero_offset[:] = self.wide - np.asarray(position_m, float) / self.metres_per_count

    def position_into(self, out: np.ndarray) -> np.ndarray:
        """Positions (6,), m, written into ``out``."""
        np.subtract(self.wide, self.zero_offset, out=out)
        out *= self.metres_per_count
        return out


class ForceDac:
    """Force -> volts -> DAC code, saturating at the amplifier's peak force.

    code = round(F / force_per_volt / volts_per_code), limited to the codes of +-peak force
    and to the converter's range (-2048..2047); ``force_of_codes`` is the inverse on codes.
    ``codes_into`` returns bit flags, both may be set: SATURATED (a requested force was
    beyond +-peak: clipped), NOT_FINITE (a non-finite force: sent as 0 N).
    """

    OK, SATURATED, NOT_FINITE = 0, 1, 2

    def __init__(self, force_per_volt_n_per_v: float, force_peak_n: float, n: int = 8):
        self.force_per_volt = float(force_per_volt_n_per_v)
        self.force_peak_n = float(force_peak_n)
        self.codes_per_newton = 1.0 / (self.force_per_volt * VOLTS_PER_CODE)
        peak_codes = np.floor(self.force_peak_n * self.codes_per_newton + 1e-9)
        self.code_high = float(min(peak_codes, CODE_MAX))
        self.code_low = float(max(-peak_codes, CODE_MIN))
        # Up to this |force| a code needs no clipping and nothing is flagged: the fast path.
        self._fast_limit_n = min(self.force_peak_n, self.code_high / self.codes_per_newton)
        self._f = np.zeros(n)
        self._g = np.zeros(n)
        self._bad = np.zeros(n, dtype=bool)

    def codes_into(self, force_n: np.ndarray, out: np.ndarray) -> int:
        """Codes of ``force_n`` (n <= 8,) into ``out[:n]`` (int64); returns the flags
        (OK, or SATURATED and/or NOT_FINITE). Allocates nothing."""
        n = len(force_n)
        f, g = self._f[:n], self._g[:n]
        np.abs(force_n, out=g)
        worst = g.max()                       # NaN propagates
        np.multiply(force_n, self.codes_per_newton, out=f)
        np.rint(f, out=f)
        status = self.OK
        if not worst <= self._fast_limit_n:   # rare path: clip, zero what is not finite
            bad = self._bad[:n]
            np.isfinite(g, out=bad)
            np.logical_not(bad, out=bad)
            if bad.any():
                status |= self.NOT_FINITE
                np.copyto(f, 0.0, where=bad)
                np.copyto(g, 0.0, where=bad)
            # Saturation is about the force asked for, not the code: a force within +-peak
            # whose code falls beyond the converter's last code (720 N -> 2048) is clipped
            # to that code silently, as a quantisation edge.
            if g.max() > self.force_peak_n:
                status |= self.SATURATED
            np.minimum(f, self.code_high, out=f)
            np.maximum(f, self.code_low, out=f)
        out[:n] = f
        return status

    def force_of_codes(self, codes: np.ndarray) -> np.ndarray:
        """Force (n,), N, that codes command."""
        return np.asarray(codes, float) / self.codes_per_newton


class VoltsDac:
    """Volts -> DAC codes for the spare channels: rounded and clipped to the converter's
    range (+-10 V, as the converter itself would); a non-finite voltage is sent as 0 V and
    reported (NOT_FINITE). Preallocated: ``codes_into`` allocates nothing."""

    OK, NOT_FINITE = 0, ForceDac.NOT_FINITE

    def __init__(self, n: int):
        self._v = np.zeros(n)
        self._bad = np.zeros(n, dtype=bool)

    def codes_into(self, volts: np.ndarray, out: np.ndarray) -> int:
        """Codes of ``volts`` (n,) into ``out`` (n,) int64; returns OK or NOT_FINITE."""
        v, bad = self._v, self._bad
        status = self.OK
        np.isfinite(volts, out=bad)
        v[:] = volts
        if not bad.all():
            status = self.NOT_FINITE
            np.logical_not(bad, out=bad)
            np.copyto(v, 0.0, where=bad)
        volts_to_codes_into(v, out, v)
        return status


class CurrentAdc:
    """ADC code -> volts -> amperes for the motor-current monitors."""

    def __init__(self, current_per_volt_a_per_v: float):
        self.amps_per_volt = float(current_per_volt_a_per_v)

    @staticmethod
    def volts_into(codes: np.ndarray, out: np.ndarray) -> np.ndarray:
        return codes_to_volts_into(codes, out)

    def amps_into(self, volts: np.ndarray, out: np.ndarray) -> np.ndarray:
        np.multiply(volts, self.amps_per_volt, out=out)
        return out
