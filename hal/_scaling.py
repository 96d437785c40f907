"""Device logic written once above the raw port: encoder unwrap, DAC and ADC scaling.

Pure arithmetic; no clock, no I/O, nothing raises on the 1 ms path. The per-leg parts run
in plain Python over lists (``EncoderUnwrap.step``, ``ForceDac.codes_list``): six values
cost about 0.1 us an operation there, against about 1 us a call for small numpy arrays,
and ``import hal`` stays free of a compiler (tests/hal/test_no_numba.py).
"""

from __future__ import annotations

import math

import numpy as np

from hal._port import (
    CODE_MAX,
    CODE_MIN,
    COUNTER_BITS,
    VOLTS_PER_CODE,
    codes_to_volts_into,
    volts_to_code,
)


class EncoderUnwrap:
    """Wide leg positions from narrow (24-bit) hardware counters, as LinuxCNC's encoder.c.

    Invariant, after every ``update``: ``wide ≡ raw (mod 2^24)``, and ``wide`` changed by the
    sign-extended modular difference of ``raw``, which is the true motion as long as a leg
    moves less than 2^23 counts (17 m at 2.08 um/count) between two updates.
    Position = (wide - zero_offset) * metres_per_count; the zero offset (in counts, not an
    integer) comes from homing or a known reference pose.

    The state is kept in Python lists (``step`` and ``positions``, the servo cycle's path:
    six values cost less in plain Python than in small numpy calls); ``wide`` (n,) int64,
    ``zero_offset`` (n,) and ``update``/``position_into`` are the array face of the same.
    """

    def __init__(self, n: int, metres_per_count: float, bits: int = COUNTER_BITS):
        self.modulus = 1 << bits
        self.half = 1 << (bits - 1)
        self.metres_per_count = float(metres_per_count)
        self._mask = self.modulus - 1
        self._last = [0] * n
        self._wide = [0] * n
        self._zero = [0.0] * n

    @property
    def wide(self) -> np.ndarray:
        """The wide counts (n,) int64 (a copy)."""
        return np.array(self._wide, dtype=np.int64)

    @property
    def wide_list(self) -> list:
        """The wide counts as a list of ints (no copy: do not change it)."""
        return self._wide

    @property
    def zero_offset(self) -> np.ndarray:
        """The zero offsets (n,), counts (a copy)."""
        return np.array(self._zero)

    def start(self, raw: np.ndarray) -> None:
        """Take the first reading: the wide count starts at the raw one."""
        self._last = [int(r) for r in raw]
        self._wide = list(self._last)

    def step(self, raw: list) -> list:
        """Accumulate one reading, ``raw`` a list of ints; returns the per-counter changes
        (a list, counts). The sign-extended modular difference: (raw - last + half) mod
        2^bits - half (the modulus is a power of two: the mod is a mask)."""
        half, mask = self.half, self._mask
        d = [((r - q + half) & mask) - half for r, q in zip(raw, self._last)]
        self._wide = [w + x for w, x in zip(self._wide, d)]
        self._last = raw
        return d

    def update(self, raw: np.ndarray) -> np.ndarray:
        """``step`` on an array: returns the per-counter change ``delta`` (n,) int64."""
        return np.array(self.step([int(r) for r in raw]), dtype=np.int64)

    def set_position(self, position_m: np.ndarray) -> None:
        """Zero offsets such that the present wide counts mean ``position_m`` (6,), m."""
        m = self.metres_per_count
        self._zero = [w - p / m for w, p in zip(self._wide, np.asarray(position_m, float).tolist())]

    def positions(self) -> list:
        """Positions (n,) as a list, m."""
        m = self.metres_per_count
        return [(w - z) * m for w, z in zip(self._wide, self._zero)]

    def position_into(self, out: np.ndarray) -> np.ndarray:
        """Positions (n,), m, written into ``out``."""
        out[:] = self.positions()
        return out


class ForceDac:
    """Force -> volts -> DAC code, saturating at the amplifier's peak force.

    code = round(F / force_per_volt / volts_per_code) (to even, as np.rint), limited to the
    codes of +-peak force and to the converter's range (-2048..2047); ``force_of_codes`` is
    the inverse on codes. ``codes_list`` and ``codes_into`` return bit flags, both may be
    set: SATURATED (a requested force was beyond +-peak: clipped), NOT_FINITE (a non-finite
    force: sent as 0 N).
    """

    OK, SATURATED, NOT_FINITE = 0, 1, 2

    def __init__(self, force_per_volt_n_per_v: float, force_peak_n: float, n: int = 8):
        self.force_per_volt = float(force_per_volt_n_per_v)
        self.force_peak_n = float(force_peak_n)
        self.codes_per_newton = 1.0 / (self.force_per_volt * VOLTS_PER_CODE)
        peak_codes = math.floor(self.force_peak_n * self.codes_per_newton + 1e-9)
        self.code_high = float(min(peak_codes, CODE_MAX))
        self.code_low = float(max(-peak_codes, CODE_MIN))
        # Up to this |force| a code needs no clipping and nothing is flagged: the fast path.
        self._fast_limit_n = min(self.force_peak_n, self.code_high / self.codes_per_newton)

    def codes_list(self, force_n: list) -> tuple[list, int]:
        """Codes (a list of ints) of ``force_n`` (a list of floats) and the flags (OK, or
        SATURATED and/or NOT_FINITE). Plain Python: the servo cycle's path."""
        cpn, fast = self.codes_per_newton, self._fast_limit_n
        codes = [round(f * cpn) if -fast <= f <= fast else None for f in force_n]  # NaN: None
        if None not in codes:
            return codes, self.OK
        status = self.OK                      # rare path: clip, zero what is not finite
        low, high = int(self.code_low), int(self.code_high)
        for i, f in enumerate(force_n):
            if codes[i] is not None:
                continue
            if not math.isfinite(f):
                status |= self.NOT_FINITE
                codes[i] = 0
                continue
            # Saturation is about the force asked for, not the code: a force within +-peak
            # whose code falls beyond the converter's last code (720 N -> 2048) is clipped
            # to that code silently, as a quantisation edge.
            if abs(f) > self.force_peak_n:
                status |= self.SATURATED
            codes[i] = min(max(round(f * cpn), low), high)
        return codes, status

    def codes_into(self, force_n: np.ndarray, out: np.ndarray) -> int:
        """Codes of ``force_n`` (n <= 8,) into ``out[:n]`` (int64); returns the flags."""
        codes, status = self.codes_list(np.asarray(force_n, float).tolist())
        out[:len(codes)] = codes
        return status

    def force_of_codes(self, codes: np.ndarray) -> np.ndarray:
        """Force (n,), N, that codes command."""
        return np.asarray(codes, float) / self.codes_per_newton


class VoltsDac:
    """Volts -> DAC codes for the spare channels: rounded and clipped to the converter's
    range (+-10 V, as the converter itself would); a non-finite voltage is sent as 0 V and
    reported (NOT_FINITE)."""

    OK, NOT_FINITE = 0, ForceDac.NOT_FINITE

    def __init__(self, n: int):
        self.n = n

    def codes_list(self, volts: list) -> tuple[list, int]:
        """Codes (a list of ints) of ``volts`` (a list of floats); OK or NOT_FINITE."""
        codes = [volts_to_code(v) if math.isfinite(v) else None for v in volts]
        if None not in codes:
            return codes, self.OK
        return [0 if c is None else c for c in codes], self.NOT_FINITE

    def codes_into(self, volts: np.ndarray, out: np.ndarray) -> int:
        """Codes of ``volts`` (n,) into ``out`` (n,) int64; returns OK or NOT_FINITE."""
        codes, status = self.codes_list(np.asarray(volts, float).tolist())
        out[:] = codes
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
