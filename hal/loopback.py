"""The ``loopback`` board: a RawPort with no hardware and no physics, and the template of a
board driver (docs/writing-a-board-driver.md).

Its DAC outputs are wired back: ADC channel i reads DAC channel i (0..7), and while a leg's
amplifier is enabled its counter runs at ``COUNTS_PER_S_PER_V`` counts per second per volt
on its DAC (an ideal velocity-mode drive). The watchdog, the 24-bit wrap and the 18-bit
timer behave as on the real board (the watchdog is hal's software one, as a driver for a
board without one uses it). It does not model forces, a plant or noise: use it to
exercise the DSP's loop, supervisor and I/O path without MuJoCo, and copy it to write a
driver: every line marked ``# HW:`` is where a real driver talks to its board instead. The
board it talks to here is hal.loopback_hardware's compiled model (``self._hw``), so that a
loopback tick costs the servo and the device logic, next to nothing for the "hardware".
"""

from __future__ import annotations

import numpy as np

from hal import (
    N_COUNTERS,
    VOLTS_PER_CODE,
    RawInputs,
    RawPort,
    SoftwareWatchdog,
)
from hal.loopback_hardware import LoopbackHardware
from shared.clock import seconds_to_ns

COUNTS_PER_S_PER_V = 10_000.0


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
        self._watchdog = SoftwareWatchdog(self.timeout_ns)   # HW: the board's own
        self._hw: LoopbackHardware | None = None             # HW: the device handle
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
        counts = rng.integers(0, 1 << 24, N_COUNTERS)      # arbitrary
        self._hw = LoopbackHardware(t_ns, counts, VOLTS_PER_CODE * COUNTS_PER_S_PER_V,
                                    self.timer_hz)        # outputs off, timer running
        self._watchdog.reset()                 # disarmed until the first write
        self._open = True

    def read_inputs(self, t_ns: int, inputs: RawInputs) -> bool:
        if not self._open:
            self.io_error = True
            return False
        dog = self._watchdog
        if t_ns >= dog.expires_ns:             # expired on the way: the bite lands on time
            self._run_until(t_ns)
        # HW: one block read of the latched registers, then unpack into ``inputs``.
        self._hw.read(t_ns, dog.bitten, inputs)
        return True

    def write_outputs(self, t_ns: int, period_ns: int, dac_codes: np.ndarray,
                      amp_enable: int) -> bool:
        if not self._open:
            self.io_error = True
            return False
        # A write on or after the watchdog's deadline is too late.
        dog = self._watchdog
        if t_ns >= dog.expires_ns:
            self._run_until(t_ns)
        # HW: one block write of the DAC registers and the enable bits; it also
        # refreshes the board's watchdog (refused, the outputs unchanged, once bitten).
        self._hw.write(t_ns, dac_codes, amp_enable, dog.refresh(t_ns))
        return True

    def reset(self, t_ns: int) -> None:
        super().reset(t_ns)
        # HW: re-arm the watchdog, clear the amplifiers' fault latches.
        self._watchdog.reset()
        self._outputs_off()

    def preset_counters(self, t_ns: int, counts: np.ndarray) -> None:
        # Optional (the suite checks the 24-bit wrap with it). HW: load the counter registers.
        self._run_until(t_ns)
        self._hw.counts[:] = counts

    def close(self) -> None:
        # HW: outputs to 0 V, enables off, release the device. Must be idempotent.
        self._outputs_off()
        self._open = False

    # ---- the loopback's "hardware" (a real driver has none of this) -----------------------
    def _run_until(self, t_ns: int) -> None:
        self._watchdog.run_until(t_ns, self._run, self._outputs_off)

    def _run(self, t_ns: int) -> None:
        """The drives from the last call to ``t_ns`` under the outputs on the pins."""
        self._hw.run(t_ns)

    def _outputs_off(self) -> None:
        if self._hw is not None:
            self._hw.outputs_off()

    # The pins, for tests and the conformance suite's broken boards: views of the model.
    @property
    def _dac(self) -> np.ndarray:
        return self._hw.dac

    @_dac.setter
    def _dac(self, codes) -> None:
        self._hw.dac[:] = codes

    @property
    def _enable(self) -> int:
        return self._hw.enable

    @_enable.setter
    def _enable(self, bits: int) -> None:
        self._hw.enable = bits
