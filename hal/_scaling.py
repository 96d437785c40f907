"""Device logic written once above the raw port: encoder unwrap, DAC and ADC scaling.

Pure arithmetic; no clock, no I/O, nothing raises on the 1 ms path. The arithmetic itself is
compiled (hal._kernels: ``Board.read`` and ``Board.write`` are one kernel call each, made of
the same kernels these classes call); these classes hold the state and the parameters and
give the array face. The kernel module is imported when one of them is built, so that
``import hal`` stays free of a compiler (tests/hal/test_no_numba.py). These classes stand
above the kernels and are not a kernel source (shared.numba_cache): an edit here recompiles
nothing. Their flags are the kernels' own, ``hal.Status`` bits.
"""

from __future__ import annotations

import math

import numpy as np

from hal._port import CODE_MAX, CODE_MIN, COUNTER_BITS, VOLTS_PER_CODE
from hal._types import Status


def _kernels():
    from hal import _kernels  # numba: loaded (or compiled) here, not at ``import hal``

    return _kernels


class EncoderUnwrap:
    """Wide leg positions from narrow (24-bit) hardware counters, as LinuxCNC's encoder.c.

    Invariant, after every ``update``: ``wide ≡ raw (mod 2^24)``, and ``wide`` changed by the
    sign-extended modular difference of ``raw``, which is the true motion as long as a leg
    moves less than 2^23 counts (17 m at 2.08 um/count) between two updates.
    Position = (wide - zero_offset) * metres_per_count; the zero offset (in counts, not an
    integer) comes from homing or a known reference pose.

    State: ``counts`` (2, n) int64 (row 0 the last raw reading, row 1 the wide counts) and
    ``zero`` (n,) float64, counts; ``Board.read``'s kernel updates them in place.
    """

    def __init__(self, n: int, metres_per_count: float, bits: int = COUNTER_BITS):
        self._k = _kernels()
        self.bits = int(bits)
        self.metres_per_count = float(metres_per_count)
        self.counts = np.zeros((2, n), np.int64)
        self.zero = np.zeros(n)
        self._delta = np.zeros(n, np.int64)

    @property
    def wide(self) -> np.ndarray:
        """The wide counts (n,) int64 (a copy)."""
        return self.counts[1].copy()

    @property
    def zero_offset(self) -> np.ndarray:
        """The zero offsets (n,), counts (a copy)."""
        return self.zero.copy()

    def start(self, raw: np.ndarray) -> None:
        """Take the first reading: the wide count starts at the raw one."""
        self.counts[:] = np.asarray(raw, np.int64)

    def update(self, raw: np.ndarray) -> np.ndarray:
        """Accumulate one reading ``raw`` (n,) ints; returns the per-counter change ``delta``
        (n,) int64: (raw - last + half) mod 2^bits - half (hal._kernels.unwrap_into)."""
        self._k.unwrap_into(np.ascontiguousarray(raw, np.int64), self.counts, self.bits,
                            self._delta)
        return self._delta.copy()

    def set_position(self, position_m: np.ndarray) -> None:
        """Zero offsets such that the present wide counts mean ``position_m`` (6,), m."""
        self.zero[:] = self.counts[1] - np.asarray(position_m, float) / self.metres_per_count

    def position_into(self, out: np.ndarray) -> np.ndarray:
        """Positions (n,), m, written into ``out``."""
        out[:] = (self.counts[1] - self.zero) * self.metres_per_count
        return out


class ForceDac:
    """Force -> volts -> DAC code, saturating at the amplifier's peak force.

    code = round(F / force_per_volt / volts_per_code) (to even, as np.rint), limited to the
    codes of +-peak force and to the converter's range (-2048..2047); ``force_of_codes`` is
    the inverse on codes. ``codes_into`` returns Status bits, both may be set: SATURATED (a
    requested force was beyond +-peak: clipped), NOT_FINITE (Status.BAD_COMMAND: a
    non-finite force, sent as 0 N).
    """

    OK, SATURATED, NOT_FINITE = 0, int(Status.SATURATED), int(Status.BAD_COMMAND)

    def __init__(self, force_per_volt_n_per_v: float, force_peak_n: float):
        self.force_per_volt = float(force_per_volt_n_per_v)
        self.force_peak_n = float(force_peak_n)
        self.codes_per_newton = 1.0 / (self.force_per_volt * VOLTS_PER_CODE)
        peak_codes = math.floor(self.force_peak_n * self.codes_per_newton + 1e-9)
        self.code_high = float(min(peak_codes, CODE_MAX))
        self.code_low = float(max(-peak_codes, CODE_MIN))
        # Up to this |force| a code needs no clipping and nothing is flagged: the fast path.
        fast_limit_n = min(self.force_peak_n, self.code_high / self.codes_per_newton)
        # hal._kernels.force_codes's parameters, in the order of its P_* indices.
        self.params = np.array([self.codes_per_newton, fast_limit_n, self.force_peak_n,
                                self.code_low, self.code_high])
        self._k = _kernels()

    def codes_into(self, force_n: np.ndarray, out: np.ndarray) -> int:
        """Codes of ``force_n`` (n <= 8,) into ``out[:n]`` (int64); returns the flags."""
        force = np.ascontiguousarray(force_n, float).reshape(-1)
        codes = np.zeros(force.size, np.int64)
        status = self._k.force_codes(force, codes, self.params)
        out[:force.size] = codes
        return status

    def force_of_codes(self, codes: np.ndarray) -> np.ndarray:
        """Force (n,), N, that codes command."""
        return np.asarray(codes, float) / self.codes_per_newton


class VoltsDac:
    """Volts -> DAC codes for the spare channels: rounded and clipped to the converter's
    range (+-10 V, as the converter itself would); a non-finite voltage is sent as 0 V and
    reported (NOT_FINITE)."""

    OK, NOT_FINITE = 0, ForceDac.NOT_FINITE

    def __init__(self) -> None:
        self._k = _kernels()

    def codes_into(self, volts: np.ndarray, out: np.ndarray) -> int:
        """Codes of ``volts`` (n,) into ``out`` (n,) int64; returns OK or NOT_FINITE."""
        v = np.ascontiguousarray(volts, float).reshape(-1)
        codes = np.zeros(v.size, np.int64)
        status = self._k.volts_codes(v, codes)
        out[:] = codes
        return status


class CurrentAdc:
    """ADC code -> volts -> amperes for the motor-current monitors."""

    def __init__(self, current_per_volt_a_per_v: float):
        self.amps_per_volt = float(current_per_volt_a_per_v)
        self._k = _kernels()

    def volts_into(self, codes: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Volts (n,) of ADC ``codes`` (n,) into ``out``."""
        v = np.zeros(len(out))
        self._k.codes_volts(np.ascontiguousarray(codes, np.int64), v)
        out[:] = v
        return out

    def amps_into(self, volts: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Amperes (n,) of monitor ``volts`` (n,) into ``out``."""
        a = np.zeros(len(out))
        self._k.volts_amps(np.ascontiguousarray(volts, float), a, self.amps_per_volt)
        out[:] = a
        return out
