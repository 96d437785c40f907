"""The loopback board's simulated hardware: what a real board does by itself, between and
during the driver's calls. A real driver has none of this (it talks to its board instead).

The model (hal.loopback describes the wiring): eight DAC outputs on the pins, read back as
they are and wired to ADC 0..7; six counters, each running at ``gain`` counts per second
per DAC code on its leg's DAC while that leg's amplifier is enabled (an ideal velocity-mode
drive), read as ``floor(count) mod 2^24``; a free-running 18-bit timer (hal.BoardTimer's
rule, ``hal._watchdog.timer_ticks``). The watchdog stays the port's (hal.SoftwareWatchdog).

Its state is one preallocated int64 array of registers (the layout and the every-cycle work
are hal._loopback_kernels': one compiled call a read or a write, run the drives to ``t_ns``,
then latch or drive), so that a loopback tick measures the servo and the device logic, not
this model. numba loads when a LoopbackHardware is built (``LoopbackPort.open``), not at
import; this class is not a kernel source (an edit here recompiles nothing).
"""

from __future__ import annotations

import numpy as np

from hal._port import N_COUNTERS, N_DAC, RawInputs


class LoopbackHardware:
    """The simulated board, powered on at ``t_ns`` with the counters at ``counts`` (6,)
    and the outputs off; ``counts_per_s_per_code``: the drives' gain; ``timer_hz``: the
    timer's clock. ``dac`` (8,) int64 and ``counts`` (6,) float64 are views of ``regs``."""

    __slots__ = ("regs", "dac", "counts", "_enable", "_outputs", "_read", "_write", "_run")

    def __init__(self, t_ns: int, counts: np.ndarray, counts_per_s_per_code: float,
                 timer_hz: int):
        from hal import _loopback_kernels as k  # numba: loaded (or compiled) here

        k.warm()
        self._read, self._write, self._run = k.loopback_read, k.loopback_write, k.loopback_run
        self.regs = regs = np.zeros(k.N_REGS, np.int64)
        floats = regs.view(np.float64)
        self.dac = regs[k.REG_DAC:k.REG_DAC + N_DAC]
        self._enable = regs[k.REG_ENABLE:k.REG_ENABLE + 1]
        self._outputs = regs[k.REG_DAC:k.REG_ENABLE + 1]     # the DACs and the enables
        self.counts = floats[k.REG_COUNTS:k.REG_COUNTS + N_COUNTERS]
        self.counts[:] = counts
        floats[k.REG_GAIN] = counts_per_s_per_code
        regs[k.REG_T] = t_ns
        regs[k.REG_TIMER_HZ] = timer_hz

    @property
    def enable(self) -> int:
        """The amplifier enables on the pins (bit mask)."""
        return int(self._enable[0])

    @enable.setter
    def enable(self, bits: int) -> None:
        self._enable[0] = bits

    def run(self, t_ns: int) -> None:
        """Run the drives to ``t_ns`` under the outputs on the pins (a time before the
        latest one run to stands still)."""
        self._run(self.regs, t_ns)

    def read(self, t_ns: int, bitten: bool, inputs: RawInputs) -> None:
        """Run to ``t_ns``, then latch every input into ``inputs`` (the status word has
        WATCHDOG_BITTEN if ``bitten``). One compiled call; allocates nothing kept."""
        inputs.timer_ticks, inputs.status, inputs.amp_enabled = self._read(
            self.regs, t_ns, bitten, inputs.counters, inputs.adc_codes,
            inputs.dac_readback_codes)

    def write(self, t_ns: int, dac_codes: np.ndarray, amp_enable: int, drive: bool) -> None:
        """Run to ``t_ns`` under the outputs on the pins, then, if ``drive``, put
        ``dac_codes`` (8,) int64 and ``amp_enable`` on them. One compiled call."""
        self._write(self.regs, t_ns, dac_codes, amp_enable, drive)

    def outputs_off(self) -> None:
        """0 V on every DAC, every enable off, now."""
        self._outputs[:] = 0
