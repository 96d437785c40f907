"""The register-level board port: what a driver for a real DSP/IO board implements.

The channels are those of the paper's board (Table 1): six programmable 24-bit encoder
counters, eight 12-bit DAC channels (+-10 V; 0..5 drive the servo amplifiers in force mode,
6..7 spare), sixteen 12-bit ADC channels (+-10 V; 0..5 motor current monitors, 6..15 spare),
an 18-bit free-running timer, an amplifier-enable output per leg, an amplifier-fault input
per leg and a DAC watchdog. A port moves raw values only: counts, codes, bits. Unwrapping,
zero offsets and scaling are device logic, written once above it (hal._board, hal._scaling).

Codes are two's-complement: DAC and ADC codes run -2048..2047 for -10 V..+10 V - 1 LSB.

Rules for a port (the conformance suite checks them):

- ``open`` may be slow and may raise StartupError; it leaves every DAC at 0 V and every
  enable off (``Board.configure`` checks that on the first read and refuses the board
  otherwise).
- ``read_inputs`` and ``write_outputs`` run every servo cycle, must not raise and must not
  allocate much (the suite bounds what 200 cycles allocate, with tracemalloc); on an I/O
  failure they return False and set the sticky ``io_error`` flag.
- The watchdog is the board's: once ``write_outputs`` has not been called for the timeout
  given in the config (``[hal.watchdog] timeout_s``), the DACs go to 0 V and the amplifier
  enables drop, and stay so (status bit WATCHDOG_BITTEN) until ``reset`` (the suite checks
  it holds off at 0.8 x and bites by 1.2 x the timeout). A board without one emulates it
  with hal.SoftwareWatchdog on the t_ns it is given (and its timer with hal.BoardTimer).
- ``read_inputs`` reports the DAC outputs as they are (readback), not as they were written.
- ``close`` leaves 0 V and no enable on the pins.
- Optional: ``truth_into`` gives the machine's true leg lengths and pose at the instant of
  the last ``read_inputs`` (a simulated board knows them; a real one returns False).
- Optional: ``preset_counters`` loads the counters (the paper's are programmable); the suite
  presets them near 2^24 and checks that they hold 24 bits. A port without it is reported
  "not verified" there.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from shared.records import (  # noqa: F401  (re-exported by hal: the board's ranges)
    ADC_BITS,
    COUNTER_BITS,
    DAC_BITS,
    FULL_SCALE_V,
    N_ADC,
    N_COUNTERS,
    N_DAC,
    N_LEGS,
    TIMER_BITS,
)

TIMINGS = ("realtime", "lockstep")     # RawPort.timing
CODE_MIN = -(1 << (DAC_BITS - 1))      # -2048
CODE_MAX = (1 << (DAC_BITS - 1)) - 1   # +2047
VOLTS_PER_CODE = FULL_SCALE_V / (1 << (DAC_BITS - 1))  # 4.88 mV, DAC and ADC alike
ALL_LEGS = (1 << N_LEGS) - 1

# Status word bits of RawInputs.status.
AMP_FAULT_SHIFT = 0                    # bits 0..5: amplifier i reports a fault
WATCHDOG_BITTEN = 1 << 8               # the DAC watchdog has fired; outputs forced to 0 V


# Volts <-> codes, DAC and ADC alike, written once. The *_into forms allocate nothing (the
# servo cycle's path); ``work`` is a float scratch array of the same shape, may be ``volts``.
def volts_to_code(volts: float) -> int:
    """The converter code nearest ``volts`` (finite), limited to CODE_MIN..CODE_MAX."""
    return int(min(max(round(volts / VOLTS_PER_CODE), CODE_MIN), CODE_MAX))


def code_to_volts(code):
    """The voltage of a code (int or integer array) -> float or float array, V."""
    return code * VOLTS_PER_CODE


def volts_to_codes_into(volts: np.ndarray, out: np.ndarray, work: np.ndarray) -> np.ndarray:
    """Codes (n,) int64 of finite ``volts`` (n,) into ``out``: nearest, limited to the range."""
    np.divide(volts, VOLTS_PER_CODE, out=work)
    np.rint(work, out=work)
    np.minimum(work, CODE_MAX, out=work)
    np.maximum(work, CODE_MIN, out=work)
    out[:] = work
    return out


def codes_to_volts_into(codes: np.ndarray, out: np.ndarray) -> np.ndarray:
    """Volts (n,) of ``codes`` (n,) into ``out`` (float)."""
    out[:] = codes               # not np.multiply(codes, ..., out=out): it casts via a buffer
    out *= VOLTS_PER_CODE
    return out


class RawInputs:
    """One cycle's raw inputs, preallocated and filled in place by ``read_inputs``.

    counters (6,) int64: the 24-bit counter values, 0..2^24-1; adc_codes (16,) int64;
    dac_readback_codes (8,) int64: the DAC outputs as they are; timer_ticks: 0..2^18-1;
    status: the status word (bits above); amp_enabled: bit mask of enables as driven.
    """

    __slots__ = ("counters", "adc_codes", "dac_readback_codes", "timer_ticks", "status",
                 "amp_enabled")

    def __init__(self) -> None:
        self.counters = np.zeros(N_COUNTERS, dtype=np.int64)
        self.adc_codes = np.zeros(N_ADC, dtype=np.int64)
        self.dac_readback_codes = np.zeros(N_DAC, dtype=np.int64)
        self.timer_ticks = 0
        self.status = 0
        self.amp_enabled = 0


class RawPort(ABC):
    """Register-level access to one DSP/IO board (see the module docstring for the rules).

    Constructed by the registry as ``PortClass(config)`` with the whole resolved Config;
    the constructor must be cheap and must not touch hardware (vendor libraries load in
    ``open``). Class attribute ``needs_wall_clock``: True for real hardware, whose watchdog
    and timer run on the wall clock (the conformance suite then sleeps for real); such a
    port runs only in ``"realtime"`` timing.

    ``timing`` is chosen by whoever runs the board (``create_board(config, timing=...)``)
    and set before ``open``: ``"realtime"``, the caller's ``t_ns`` is the time (wall clock
    or virtual); ``"lockstep"``, a port that models time (the simulated plant) advances it by
    exactly each write's ``period_ns``. A port without a model of time treats both alike.
    """

    name: str = "?"
    needs_wall_clock: bool = True
    timer_hz: int = 1
    timing: str = "realtime"

    def __init__(self, config) -> None:
        self.config = config
        self.io_error = False

    @abstractmethod
    def open(self, t_ns: int) -> None:
        """Connect to the board, load vendor libraries, outputs 0 V, enables off.

        Raises StartupError naming what is missing.
        """

    @abstractmethod
    def read_inputs(self, t_ns: int, inputs: RawInputs) -> bool:
        """Latch and copy every input into ``inputs``. False (and io_error) on failure."""

    @abstractmethod
    def write_outputs(self, t_ns: int, period_ns: int, dac_codes: np.ndarray,
                      amp_enable: int) -> bool:
        """Drive the DACs (8,) int64 codes and the enables (bit mask), refresh the watchdog.

        ``period_ns`` is the servo period: the time until the next write is expected.
        False (and io_error) on failure.
        """

    def reset(self, t_ns: int) -> None:
        """Re-arm the watchdog, clear latched amplifier faults and io_error (not real time)."""
        self.io_error = False

    def preset_counters(self, t_ns: int, counts: np.ndarray) -> None:
        """Optional (not real time): load the counters with ``counts`` (6,) int64, each
        0..2^24-1; the next ``read_inputs`` shows them (plus any motion since). Raise
        OperationError naming the board if it fails. Default: NotImplementedError, a
        board that cannot (``Board.preset_counters`` calls it)."""
        raise NotImplementedError(f"board {self.name!r} cannot preset its counters")

    def truth_into(self, leg_length_m: np.ndarray, pose_m_rad: np.ndarray) -> bool:
        """Optional (every cycle, must not raise): the true leg lengths (6,) m and pose (6,)
        m, rad at the instant of the last ``read_inputs``, into the caller's arrays; True
        if filled. Default: False, a board that does not know the truth (real hardware)."""
        return False

    def on_activate(self) -> None:
        """``Board.activate`` calls it (not real time): the servo loop starts with the next
        read or write. A port whose model keeps its own clock starts that clock there (the
        simulated plant in realtime). Default: nothing."""

    @abstractmethod
    def close(self) -> None:
        """Outputs 0 V, enables off, release the board. Idempotent."""
