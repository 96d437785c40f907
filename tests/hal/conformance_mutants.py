"""Broken loopback boards, each with one defect the conformance suite must catch
(tests/hal/test_conformance_catches.py runs the suite against them in a subprocess)."""

from __future__ import annotations

import time

import numpy as np

from hal import RawPort
from hal.loopback import LoopbackPort
from hal.sim import SimPort


class EarlyBite(LoopbackPort):
    """The watchdog bites after 0.3 x the configured timeout."""
    def __init__(self, config):
        super().__init__(config)
        self._watchdog.timeout_ns = self.timeout_ns * 3 // 10


class LateBite(LoopbackPort):
    """The watchdog bites after 2 x the configured timeout."""
    def __init__(self, config):
        super().__init__(config)
        self._watchdog.timeout_ns = self.timeout_ns * 2


class NoWatchdog(LoopbackPort):
    def _run_until(self, t_ns):
        self._run(t_ns)


class OpenKeepsOutputs(LoopbackPort):
    """open() leaves the outputs of a previous session on the pins."""
    def open(self, t_ns):
        super().open(t_ns)
        self._dac = [1000] * len(self._dac)
        self._enable = 0b111111


class EnableIgnored(LoopbackPort):
    """The amplifiers are enabled whatever is written."""
    def write_outputs(self, t_ns, period_ns, dac_codes, amp_enable):
        return super().write_outputs(t_ns, period_ns, dac_codes, 0b111111)


class ReadbackEchoes(LoopbackPort):
    """Reports the codes last written, not the pins (wrong after a bite)."""
    _shadow = None

    def write_outputs(self, t_ns, period_ns, dac_codes, amp_enable):
        self._shadow = dac_codes.copy()
        return super().write_outputs(t_ns, period_ns, dac_codes, amp_enable)

    def read_inputs(self, t_ns, inputs):
        ok = super().read_inputs(t_ns, inputs)
        if self._shadow is not None:
            inputs.dac_readback_codes[:] = self._shadow
        return ok


class ResetKeepsBite(LoopbackPort):
    def reset(self, t_ns):
        self.io_error = False


class SimCloseKeepsOutputs(SimPort):
    """close() leaves the DACs and the enables as they were."""
    def close(self):
        pass


class AllocHeavy(LoopbackPort):
    """Allocates 4 MB of scratch memory every read."""
    def read_inputs(self, t_ns, inputs):
        scratch = [np.ones(10_000) for _ in range(50)]
        inputs.timer_ticks = len(scratch)
        return super().read_inputs(t_ns, inputs)


class Leaky(LoopbackPort):
    """Keeps 8 kB of every write."""
    kept: list = []

    def write_outputs(self, t_ns, period_ns, dac_codes, amp_enable):
        self.kept.append(np.ones(1000))
        return super().write_outputs(t_ns, period_ns, dac_codes, amp_enable)


class BusTimeout(OSError):
    """A driver's own exception."""


class FlakyRead(LoopbackPort):
    """One read in 10 raises the driver's own BusTimeout (the other nine are fine)."""
    reads = 0

    def read_inputs(self, t_ns, inputs):
        self.reads += 1
        if self.reads % 10 == 0:
            raise BusTimeout(f"bus timeout on read {self.reads}")
        return super().read_inputs(t_ns, inputs)


class FlakyWrite(LoopbackPort):
    """One write in 10 fails the way the contract says: False and io_error."""
    writes = 0

    def write_outputs(self, t_ns, period_ns, dac_codes, amp_enable):
        self.writes += 1
        if self.writes % 10 == 0:
            self.io_error = True
            return False
        return super().write_outputs(t_ns, period_ns, dac_codes, amp_enable)


class Counter16(LoopbackPort):
    """Counters that wrap at 16 bits instead of 24."""
    def read_inputs(self, t_ns, inputs):
        ok = super().read_inputs(t_ns, inputs)
        inputs.counters &= 0xFFFF
        return ok


class NoPreset(LoopbackPort):
    """A correct board that cannot preset its counters: "not verified", not a failure."""
    preset_counters = RawPort.preset_counters


class CtorFails(LoopbackPort):
    """The constructor raises (a setting it cannot use)."""
    def __init__(self, config):
        raise ValueError("address 'nowhere' is not a device path")


class OpenFails(LoopbackPort):
    """open() raises the driver's own error (no board on the bus)."""
    def open(self, t_ns):
        raise BusTimeout("no answer from the board at /dev/dsp0")


class OpenBlocks(LoopbackPort):
    """open() never returns (an hour: a board that does not answer)."""
    def open(self, t_ns):
        time.sleep(3600)


BLOCK_AT_READ = 260      # past the allocation test's 222 reads: only the long test gets here


class BlocksInRead(LoopbackPort):
    """Read number BLOCK_AT_READ blocks (an hour: a hung bus)."""
    reads = 0

    def read_inputs(self, t_ns, inputs):
        self.reads += 1
        if self.reads == BLOCK_AT_READ:
            time.sleep(3600)
        return super().read_inputs(t_ns, inputs)


class BlocksHard(BlocksInRead):
    """Blocks like BlocksInRead and swallows the suite's timeout too (a call that does
    not return even to a signal)."""
    def read_inputs(self, t_ns, inputs):
        try:
            return super().read_inputs(t_ns, inputs)
        except BaseException:
            time.sleep(3600)
            raise


class WallLoopback(LoopbackPort):
    """A correct board on the wall clock (the suite sleeps for real)."""
    needs_wall_clock = True


# mutant -> the suite test that must fail for it (None: the board must pass)
EXPECTED_FAILURES = {
    "hal.loopback:LoopbackPort": None,
    "EarlyBite": "test_watchdog_bites_at_its_timeout_and_holds_until_reset",
    "LateBite": "test_watchdog_bites_at_its_timeout_and_holds_until_reset",
    "NoWatchdog": "test_watchdog_bites_at_its_timeout_and_holds_until_reset",
    "OpenKeepsOutputs": "test_the_board_constructs_and_configures",   # configure refuses it
    "EnableIgnored": "test_inactive_board_drives_zero_volts",
    "ReadbackEchoes": "test_watchdog_bites_at_its_timeout_and_holds_until_reset",
    "ResetKeepsBite": "test_watchdog_bites_at_its_timeout_and_holds_until_reset",
    "SimCloseKeepsOutputs": "test_deactivate_and_close_drive_zero",
    "AllocHeavy": "test_read_and_write_do_not_allocate_much",
    "Leaky": "test_read_and_write_do_not_allocate_much",
    "hal.sim:SimPort": None,
    "FlakyRead": "test_no_port_call_fails_over_many_cycles",
    "FlakyWrite": "test_no_port_call_fails_over_many_cycles",
    "Counter16": "test_counters_hold_24_bits",
    "NoPreset": None,
}

# Run apart, with a short --board-test-timeout: the suite's deadline stops them.
BLOCKING = {"BlocksInRead": "test_no_port_call_fails_over_many_cycles"}
