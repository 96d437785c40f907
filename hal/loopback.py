"""The ``loopback`` board: a RawPort with no hardware and no physics, and the template of a
board driver (docs/writing-a-board-driver.md).

Its DAC outputs are wired back: ADC channel i reads DAC channel i (0..7), and while a leg's
amplifier is enabled its counter runs at ``COUNTS_PER_S_PER_V`` counts per second per volt
on its DAC (an ideal velocity-mode drive). The watchdog, the 24-bit wrap and the 18-bit
timer behave as on the real board (the watchdog and the timer are hal's software ones, as a
driver for a board without them uses them). It does not model forces, a plant or noise: use it to
exercise the DSP's loop, supervisor and I/O path without MuJoCo, and copy it to write a
driver: every line marked ``# HW:`` is where a real driver talks to its board instead.
"""

from __future__ import annotations

import math

import numpy as np

from hal import (
    COUNTER_BITS,
    N_COUNTERS,
    N_DAC,
    N_LEGS,
    VOLTS_PER_CODE,
    WATCHDOG_BITTEN,
    BoardTimer,
    RawInputs,
    RawPort,
    SoftwareWatchdog,
)
from shared.clock import seconds_to_ns

COUNTS_PER_S_PER_V = 10_000.0
_COUNTER_MASK = (1 << COUNTER_BITS) - 1


class LoopbackPort(RawPort):
    """Outputs wired to inputs (see module docstring)."""

    name = "loopback"
    needs_wall_clock = False   # HW: True - a real board's watchdog and timer run on their own
    timer_hz = 1_000_000

    def __init__(self, config):
        # Cheap and hardware-free: read settings, import nothing vendor-specific here.
        super().__init__(config)
        self.address = config.hal.address              # HW: device path, IP address, ...
        self.timeout_ns = seconds_to_ns(config.hal.watchdog.timeout_s)
        # Plain lists: a few values a cycle cost less in Python than in small numpy calls.
        self._dac = [0] * N_DAC
        self._enable = 0
        self._counts = [0.0] * N_COUNTERS
        self._watchdog = SoftwareWatchdog(self.timeout_ns)   # HW: the board's own
        self._timer = BoardTimer(self.timer_hz)              # HW: the board's own
        self._t_ns = 0
        self._open = False

    def open(self, t_ns: int) -> None:
        # HW: load the vendor library here, so that a missing one fails this backend only:
        #     try:
        #         import vendor_dsp
        #     except ModuleNotFoundError as exc:
        #         raise StartupError("board 'myboard': needs vendor_dsp (pip install ...)")
        #     self._dev = vendor_dsp.open(self.address or "/dev/dsp0")
        #     self._dev.set_watchdog(self.timeout_ns)
        rng = np.random.default_rng(0)
        self._counts = [float(c) for c in rng.integers(0, 1 << 24, N_COUNTERS)]  # arbitrary
        self._dac = [0] * N_DAC
        self._enable = 0
        self._watchdog.reset()                 # disarmed until the first write
        self._t_ns = t_ns
        self._open = True

    def read_inputs(self, t_ns: int, inputs: RawInputs) -> bool:
        if not self._open:
            self.io_error = True
            return False
        self._run_until(t_ns)
        # HW: one block read of the latched registers, then unpack into ``inputs``.
        inputs.counters[:] = [math.floor(c) & _COUNTER_MASK for c in self._counts]
        inputs.adc_codes[:N_DAC] = self._dac          # ADC 8..15 read 0 V (RawInputs' zeros)
        inputs.dac_readback_codes[:] = self._dac
        inputs.timer_ticks = self._timer.ticks(t_ns)
        inputs.status = WATCHDOG_BITTEN if self._watchdog.bitten else 0
        inputs.amp_enabled = self._enable
        return True

    def write_outputs(self, t_ns: int, period_ns: int, dac_codes: np.ndarray,
                      amp_enable: int) -> bool:
        if not self._open:
            self.io_error = True
            return False
        # A write on or after the watchdog's deadline is too late.
        self._run_until(t_ns)
        if self._watchdog.refresh(t_ns):
            # HW: one block write of the DAC registers and the enable bits; it also
            # refreshes the board's watchdog.
            self._dac = dac_codes.tolist()
            self._enable = amp_enable
        return True

    def reset(self, t_ns: int) -> None:
        super().reset(t_ns)
        # HW: re-arm the watchdog, clear the amplifiers' fault latches.
        self._watchdog.reset()
        self._outputs_off()

    def preset_counters(self, t_ns: int, counts: np.ndarray) -> None:
        # Optional (the suite checks the 24-bit wrap with it). HW: load the counter registers.
        self._run_until(t_ns)
        self._counts = [float(c) for c in counts]

    def close(self) -> None:
        # HW: outputs to 0 V, enables off, release the device. Must be idempotent.
        self._outputs_off()
        self._open = False

    # ---- the loopback's "hardware" (a real driver has none of this) -----------------------
    def _run_until(self, t_ns: int) -> None:
        self._watchdog.run_until(t_ns, self._run, self._outputs_off)

    def _outputs_off(self) -> None:
        self._dac = [0] * N_DAC
        self._enable = 0

    def _run(self, t_ns: int) -> None:
        """The drives from the last call to ``t_ns`` under the outputs on the pins."""
        dt = max(t_ns - self._t_ns, 0) * 1e-9
        self._t_ns = max(t_ns, self._t_ns)
        enable = self._enable
        if enable and dt:
            gain = VOLTS_PER_CODE * COUNTS_PER_S_PER_V * dt
            counts, dac = self._counts, self._dac
            for i in range(N_LEGS):
                if enable >> i & 1:
                    counts[i] += dac[i] * gain
