"""The loopback board's simulated hardware as compiled kernels, and its register layout.

The model (hal.loopback describes the wiring, hal.loopback_hardware holds the state): eight
DAC outputs on the pins, read back as they are and wired to ADC 0..7; six counters, each
running at ``gain`` counts per second per DAC code on its leg's DAC while that leg's
amplifier is enabled (an ideal velocity-mode drive), read as ``floor(count) mod 2^24``; a
free-running 18-bit timer (hal.BoardTimer's rule, ``hal._watchdog.timer_ticks``, compiled).

Not device logic (that is hal._kernels, which knows nothing of this board): a module of its
own, so that an edit here recompiles only these kernels (shared.numba_cache keys a kernel's
cache on the sources it imports). Loaded when a LoopbackHardware is built, never by
``import hal`` (tests/hal/test_no_numba.py).
"""

from __future__ import annotations

import numpy as np
from numba import njit, types

from hal._port import (
    ALL_LEGS,
    COUNTER_BITS,
    N_ADC,
    N_COUNTERS,
    N_DAC,
    N_LEGS,
    TIMER_BITS,
    WATCHDOG_BITTEN,
)
from hal._watchdog import timer_ticks
from shared import numba_cache

numba_cache.install()  # before the first @njit (see shared.numba_cache)

# The register layout: one int64 array, the counts and the gain float64 words through a view.
REG_DAC = 0                        # N_DAC words: the DAC codes on the pins
REG_ENABLE = REG_DAC + N_DAC       # the amplifier enables as driven, bit i for leg i + 1
REG_T = REG_ENABLE + 1             # the latest t_ns the model has run to, ns
REG_TIMER_HZ = REG_T + 1           # the timer's clock, Hz
REG_COUNTS = REG_TIMER_HZ + 1      # N_COUNTERS float64 words: the counters, counts
REG_GAIN = REG_COUNTS + N_COUNTERS  # float64: counts per second per DAC code while enabled
N_REGS = REG_GAIN + 1
TIMER_MASK = (1 << TIMER_BITS) - 1
_COUNTER_MASK = (1 << COUNTER_BITS) - 1

_I, _W = types.int64, types.int64[::1]

# BoardTimer's rule, the one definition (hal._watchdog), compiled.
_ticks = njit(_I(_I, _I, _I), cache=True, nogil=True)(timer_ticks)


@njit(types.void(_W, _I), cache=True, nogil=True)
def loopback_run(regs, t_ns):                                         # pragma: no cover
    """The drives from the model's time ``regs[REG_T]`` to ``t_ns`` under the outputs on the
    pins: each enabled leg's count += code * (gain * dt), dt in s (float64, the order of the
    Python model it replaced: tests/hal/test_loopback_hardware.py); time only moves forward."""
    floats = regs.view(np.float64)
    dt = max(t_ns - regs[REG_T], 0) * 1e-9
    regs[REG_T] = max(t_ns, regs[REG_T])
    enable = regs[REG_ENABLE]
    if enable and dt:
        gain = floats[REG_GAIN] * dt
        for i in range(N_LEGS):
            if enable >> i & 1:
                floats[REG_COUNTS + i] += regs[REG_DAC + i] * gain


@njit(types.UniTuple(_I, 3)(_W, _I, types.boolean, _W, _W, _W), cache=True, nogil=True)
def loopback_read(regs, t_ns, bitten, counters, adc, dac_readback):   # pragma: no cover
    """Run to ``t_ns``, then latch: ``counters`` (6,) floor(count) mod 2^24, ``adc[:8]`` and
    ``dac_readback`` (8,) the DAC codes on the pins (ADC 8..15 untouched). Returns
    (timer ticks, status word: WATCHDOG_BITTEN if ``bitten``, the enables)."""
    loopback_run(regs, t_ns)
    floats = regs.view(np.float64)
    for i in range(min(N_COUNTERS, counters.size)):
        counters[i] = np.int64(np.floor(floats[REG_COUNTS + i])) & _COUNTER_MASK
    for i in range(min(N_DAC, adc.size, dac_readback.size)):
        adc[i] = regs[REG_DAC + i]
        dac_readback[i] = regs[REG_DAC + i]
    status = WATCHDOG_BITTEN if bitten else 0
    return _ticks(t_ns, regs[REG_TIMER_HZ], TIMER_MASK), status, regs[REG_ENABLE]


@njit(types.void(_W, _I, _W, _I, types.boolean), cache=True, nogil=True)
def loopback_write(regs, t_ns, dac_codes, amp_enable, drive):         # pragma: no cover
    """Run to ``t_ns`` under the outputs on the pins; then, if ``drive``, put ``dac_codes``
    (8,) and ``amp_enable`` on them."""
    loopback_run(regs, t_ns)
    if drive:
        for i in range(min(N_DAC, dac_codes.size)):
            regs[REG_DAC + i] = dac_codes[i]
        regs[REG_ENABLE] = amp_enable


def warm() -> None:
    """Run each kernel once (loaded or compiled at import: eager signatures)."""
    regs = np.zeros(N_REGS, np.int64)
    loopback_write(regs, 1, np.ones(N_DAC, np.int64), ALL_LEGS, True)
    loopback_read(regs, 2, False, np.zeros(N_COUNTERS, np.int64), np.zeros(N_ADC, np.int64),
                  np.zeros(N_DAC, np.int64))
