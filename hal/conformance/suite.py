"""The board conformance suite (see hal.conformance). Fixtures: hal.conformance.plugin.

Every test keeps the amplifiers disabled, so a real machine does not move.
"""

from __future__ import annotations

import tracemalloc
import warnings

import numpy as np
import pytest

from hal import (
    COUNTER_BITS,
    STICKY,
    TIMER_BITS,
    VOLTS_PER_CODE,
    BoardState,
    Command,
    RawInputs,
    Status,
    code_to_volts,
    create_board,
)
from hal.conformance._deadline import raised_at
from shared.clock import seconds_to_ns
from shared.errors import OperationError
from shared.geometry import leg_lengths


def period(board) -> int:
    """The servo period the suite cycles at: the board's ``[dsp] period_ns``, ns (the
    watchdog's timeout is at least two of them)."""
    return board.config.dsp.period_ns


def cycle(board, clock, command, n=1):
    """n servo cycles (read, write, wait for the next period); returns the last feedback."""
    period_ns, deadline = period(board), clock.now_ns()
    for _ in range(n):
        fb = board.read(clock.now_ns(), period_ns)
        board.write(clock.now_ns(), period_ns, command)
        deadline += period_ns
        clock.sleep_until_ns(deadline)
    return board.read(clock.now_ns(), period_ns) if n else fb


def port_report(board) -> str:
    """What the board's port calls did: how many failed, and the driver's own exception
    (type, message, where it was raised) if one raised."""
    exc = board.last_port_error
    failed = f"{board.port_failures} read_inputs/write_outputs call(s) failed"
    if exc is None:
        return (f"{failed}, none raised (returned False; io_error "
                f"{'set' if board.port.io_error else 'not set'})")
    return f"{failed}; the last raised {type(exc).__qualname__}: {exc}{raised_at(exc)}"


def status_report(board, status: int) -> str:
    """The status word, with the port's report when it holds IO_ERROR."""
    text = repr(Status(status))
    return f"{text}: {port_report(board)}" if status & Status.IO_ERROR else text


def wait_ns(clock, dt_ns):
    """Let at least ``dt_ns`` pass from now (a stall of the loop)."""
    clock.sleep_until_ns(clock.now_ns() + dt_ns)


def expected_volts(board, force_n):
    """DAC volts the device logic must produce for ``force_n``: rounded, limited codes."""
    codes = np.rint(np.asarray(force_n) * board.dac.codes_per_newton)
    return code_to_volts(np.clip(codes, board.dac.code_low, board.dac.code_high))


def test_the_board_constructs_and_configures(board_config):
    """First: a board that cannot be constructed, configured and closed fails here, with
    the one line that says why (the board_config fixture checks it, once per board), and
    every other test of that board is skipped as "not run"."""
    assert board_config.hal.board


def test_lifecycle_and_its_transitions(board_config, clock, timing):
    b = create_board(board_config, timing=timing)
    assert b.state is BoardState.UNCONFIGURED
    assert b.read(clock.now_ns(), period(b)).status & Status.NOT_READY
    with pytest.raises(OperationError):
        b.activate()
    b.configure(clock.now_ns())
    assert b.state is BoardState.INACTIVE
    with pytest.raises(OperationError):
        b.deactivate(clock.now_ns())
    b.activate()
    assert b.state is BoardState.ACTIVE
    with pytest.raises(OperationError):
        b.reset_faults(clock.now_ns())   # only where nothing can move
    b.deactivate(clock.now_ns())
    assert b.state is BoardState.INACTIVE
    b.close()
    b.close()
    assert b.state is BoardState.CLOSED
    assert b.write(clock.now_ns(), period(b), Command()) & Status.NOT_READY


def test_outputs_are_at_rest_right_after_configure(board, clock):
    """INACTIVE from the start: the first read after configure (no write yet) shows 0 V on
    every DAC and no amplifier enabled. (Board.configure refuses a board that does not.)"""
    fb = board.read(clock.now_ns(), period(board))
    assert np.all(fb.dac_v == 0.0), fb.dac_v
    assert fb.amp_enabled == 0
    assert fb.status & STICKY == 0, status_report(board, fb.status)


def test_feedback_after_configure_is_plausible(board, clock, board_config):
    fb = cycle(board, clock, Command(), 3)
    g = board_config.machine.geometry
    assert np.all(np.isfinite(fb.leg_length_m))
    assert np.all(fb.leg_length_m > g.leg_length_min_m - 0.01)
    assert np.all(fb.leg_length_m < g.leg_length_max_m + 0.01)
    assert np.all(np.abs(fb.adc_v) <= 10.0)
    assert np.all((fb.raw_counts >= 0) & (fb.raw_counts < 1 << COUNTER_BITS))
    assert 0 <= fb.timer_ticks < 1 << TIMER_BITS
    assert fb.status & STICKY == 0, status_report(board, fb.status)


def test_reference_pose_sets_the_zero_offsets(board, clock, board_config):
    fb = board.read(clock.now_ns(), period(board))
    pose = np.asarray(board_config.hal.homing.reference_pose)
    reference = leg_lengths(board_config.machine.geometry, pose)
    step = board_config.machine.actuator.metres_per_count
    assert np.allclose(fb.leg_length_m, reference, atol=3 * step)


def test_counts_and_lengths_agree(board, clock, board_config):
    fb = board.read(clock.now_ns(), period(board))
    assert np.all((fb.counts - fb.raw_counts) % (1 << COUNTER_BITS) == 0)
    target = fb.leg_length_m + 0.001 * np.arange(6)
    board.home(target)
    fb = board.read(clock.now_ns(), period(board))
    step = board_config.machine.actuator.metres_per_count
    assert np.allclose(fb.leg_length_m, target, atol=3 * step)


def test_inactive_board_drives_zero_volts(board, clock):
    cmd = Command()
    cmd.force_n[:] = [100, -200, 300, -400, 500, -600]
    cmd.aux_v[:] = [1.0, -1.0]
    cmd.enable = True          # refused: the board is INACTIVE
    status = board.write(clock.now_ns(), period(board), cmd)
    assert status & Status.NOT_ACTIVE
    fb = board.read(clock.now_ns(), period(board))
    assert np.all(fb.dac_v == 0.0)
    assert fb.amp_enabled == 0


def test_active_board_quantises_forces_to_the_dac(board, clock):
    board.activate()
    cmd = Command()          # enable stays False: the amplifiers ignore the DACs
    for force in ([0.0, 1.0, -1.0, 100.0, -250.5, 719.0], [0.17, -0.17, 0.18, 360.0, -1e-3, 5]):
        cmd.force_n[:] = force
        assert board.write(clock.now_ns(), period(board), cmd) & (Status.SATURATED |
                                                               Status.BAD_COMMAND) == 0
        fb = board.read(clock.now_ns(), period(board))
        assert np.allclose(fb.dac_v[:6], expected_volts(board, force), atol=1e-12)
        assert fb.amp_enabled == 0


def test_forces_beyond_the_peak_saturate(board, clock, board_config):
    board.activate()
    peak = board_config.machine.actuator.force_peak_n
    cmd = Command()
    cmd.force_n[:] = [peak * 2, -peak * 2, peak * 1.01, 10, -10, 0]
    assert board.write(clock.now_ns(), period(board), cmd) & Status.SATURATED
    fb = board.read(clock.now_ns(), period(board))
    assert fb.dac_v[0] == pytest.approx(code_to_volts(board.dac.code_high))
    assert fb.dac_v[1] == pytest.approx(code_to_volts(board.dac.code_low))
    assert np.all(np.abs(fb.dac_v[:3]) * board.dac.force_per_volt <= peak)


def test_non_finite_forces_become_zero_and_never_raise(board, clock):
    board.activate()
    cmd = Command()
    cmd.force_n[:] = [np.nan, np.inf, -np.inf, 50.0, 0.0, 0.0]
    status = board.write(clock.now_ns(), period(board), cmd)
    assert status & Status.BAD_COMMAND
    fb = board.read(clock.now_ns(), period(board))
    assert np.all(fb.dac_v[:3] == 0.0)
    assert fb.dac_v[3] == pytest.approx(expected_volts(board, [50.0])[0])


def test_spare_dac_channels(board, clock):
    board.activate()
    cmd = Command()
    cmd.aux_v[:] = [2.5, -12.0]
    board.write(clock.now_ns(), period(board), cmd)
    fb = board.read(clock.now_ns(), period(board))
    assert fb.dac_v[6] == pytest.approx(2.5, abs=VOLTS_PER_CODE)
    assert fb.dac_v[7] == pytest.approx(-10.0)


class Calls:
    """Servo calls that keep track of the longest time the board may have gone without a
    write: from the start of the last write to the end of each later call (an upper bound,
    exact on a virtual clock). On the wall clock a VM or the OS may stall the test for longer
    than the watchdog's timeout; the assertions that need "no bite" then step aside."""

    def __init__(self, board, clock):
        self.board, self.clock = board, clock
        self.write_start_ns = None      # disarmed until the first write
        self.write_end_ns = None
        self.longest_ns = 0

    def read(self):
        fb = self.board.read(self.clock.now_ns(), period(self.board))
        self._seen()
        return fb

    def write(self, command):
        start = self.clock.now_ns()
        status = self.board.write(start, period(self.board), command)
        self._seen()
        self.write_start_ns, self.write_end_ns = start, self.clock.now_ns()
        return status

    def cycles(self, command, n):
        deadline = self.clock.now_ns()
        for _ in range(n):
            self.read()
            self.write(command)
            deadline += period(self.board)
            self.clock.sleep_until_ns(deadline)
        return self.read()

    def since_write_ns(self):
        """Time since the last write ended: a lower bound of the board's gap."""
        return self.clock.now_ns() - self.write_end_ns

    def _seen(self):
        if self.write_start_ns is not None:
            self.longest_ns = max(self.longest_ns, self.clock.now_ns() - self.write_start_ns)


def _no_bite_expected(calls, timeout_ns, what):
    """True if every gap stayed below the timeout; else say why the check is skipped."""
    if calls.longest_ns < timeout_ns:
        return True
    warnings.warn(f"{what}: not checked, a gap of {calls.longest_ns / 1e6:.3f} ms reached the "
                  f"watchdog timeout of {timeout_ns / 1e6:.3f} ms (the test was stalled)")
    return False


def test_watchdog_bites_at_its_timeout_and_holds_until_reset(board, clock, board_config):
    """Not refreshed for 0.8 x timeout: no bite; for 1.2 x timeout: 0 V on every DAC, the
    WATCHDOG bit, and writes do not revive the outputs until reset_faults."""
    timeout_ns = seconds_to_ns(board_config.hal.watchdog.timeout_s)
    board.activate()
    cmd = Command()
    cmd.force_n[:] = 100.0
    calls = Calls(board, clock)
    fb = calls.cycles(cmd, 3)
    if _no_bite_expected(calls, timeout_ns, "outputs while refreshed"):
        assert np.all(fb.dac_v[:6] != 0.0) and fb.status & Status.WATCHDOG == 0
    calls.write(cmd)
    wait_ns(clock, timeout_ns * 8 // 10)                 # the loop stalls: 0.8 x timeout
    fb = calls.read()
    if _no_bite_expected(calls, timeout_ns, "no bite before the timeout"):
        assert fb.status & Status.WATCHDOG == 0, "the watchdog bit before its timeout"
        assert np.allclose(fb.dac_v[:6], expected_volts(board, cmd.force_n))
    wait_ns(clock, timeout_ns * 4 // 10)                 # 1.2 x timeout since the write
    assert calls.since_write_ns() >= timeout_ns * 12 // 10
    fb = calls.read()
    assert fb.status & Status.WATCHDOG, "no bite 1.2 x the timeout after the last write"
    assert np.all(fb.dac_v == 0.0) and fb.amp_enabled == 0
    fb = calls.cycles(cmd, 2)                  # writes after a bite do not revive the outputs
    assert np.all(fb.dac_v == 0.0) and fb.status & Status.WATCHDOG
    board.deactivate(clock.now_ns())
    board.reset_faults(clock.now_ns())
    board.activate()
    calls = Calls(board, clock)                # re-armed by the first write
    fb = calls.cycles(cmd, 2)
    if _no_bite_expected(calls, timeout_ns, "outputs after reset"):
        assert fb.status & STICKY == 0, status_report(board, fb.status)
        assert np.allclose(fb.dac_v[:6], expected_volts(board, cmd.force_n))


def test_read_and_write_do_not_allocate_much(board, clock):
    """The hot path allocates little and keeps nothing: over 200 cycles (after a warm-up)
    the memory traced by tracemalloc grows by less than NET_BYTES and never peaks more than
    PEAK_BYTES above the start. Generous bounds (the built-in boards stay near 2 kB): they
    catch per-cycle scratch arrays of real size and leaks, not a stray Python object."""
    board.activate()
    cmd = Command()                 # enable stays False
    cmd.force_n[:] = 100.0
    cmd.aux_v[:] = [1.0, -1.0]
    cycle(board, clock, cmd, 20)
    started = not tracemalloc.is_tracing()
    if started:
        tracemalloc.start()
    try:
        tracemalloc.reset_peak()
        before, _ = tracemalloc.get_traced_memory()
        cycle(board, clock, cmd, 200)
        after, peak = tracemalloc.get_traced_memory()
    finally:
        if started:
            tracemalloc.stop()
    assert after - before < NET_BYTES, f"{after - before} bytes kept by 200 cycles"
    assert peak - before < PEAK_BYTES, f"{peak - before} bytes allocated at once in 200 cycles"


NET_BYTES = 64 * 1024
PEAK_BYTES = 256 * 1024


MANY_CYCLES = 300     # > 200: a port that fails one call in 100 fails here 95 % of the time


def test_no_port_call_fails_over_many_cycles(board, clock):
    """MANY_CYCLES servo cycles (ACTIVE, enables off, a force on every DAC): not one
    read_inputs or write_outputs fails (returns False or raises). The sticky IO_ERROR bit
    hides how often a port fails; the board counts each failed call."""
    board.activate()
    cmd = Command()
    cmd.force_n[:] = [50.0, -50.0, 100.0, -100.0, 150.0, -150.0]
    fb = cycle(board, clock, cmd, MANY_CYCLES)
    assert board.port_failures == 0, port_report(board)
    assert fb.status & STICKY == 0, status_report(board, fb.status)


# Counter values near 2^24 with distinct high and low bits: a counter narrower than 24 bits
# cannot hold any of them (it shows them modulo its own range).
PRESETS = (1 << 24) - np.array([1, 2, 3, 1000, (1 << 16) + 7, (1 << 20) + 3])


def test_counters_hold_24_bits(board, clock, board_config):
    """Preset (RawPort.preset_counters) near 2^24: the counters read back what was loaded
    (within 2 counts of motion), the leg lengths do not move and the wide counts stay
    congruent to them (mod 2^24). The amplifiers stay off, so no motion carries a counter
    across the wrap itself: reading back 24 bits is what shows a narrower counter. A board
    that cannot preset its counters is reported "not verified" (a skip)."""
    before = board.read(clock.now_ns(), period(board)).leg_length_m.copy()
    try:
        board.preset_counters(clock.now_ns(), PRESETS)
    except NotImplementedError as exc:
        pytest.skip(f"not verified: the 24-bit counters ({exc}; implement "
                    "RawPort.preset_counters to check them)")
    fb = cycle(board, clock, Command(), 3)
    half, modulus = 1 << (COUNTER_BITS - 1), 1 << COUNTER_BITS
    off = (fb.raw_counts - PRESETS + half) % modulus - half
    assert np.all(np.abs(off) <= 2), \
        f"counters preset to {PRESETS.tolist()} read {fb.raw_counts.tolist()}"
    step = board_config.machine.actuator.metres_per_count
    assert np.allclose(fb.leg_length_m, before, atol=3 * step)
    assert np.all((fb.counts - fb.raw_counts) % modulus == 0)
    assert fb.status & STICKY == 0, status_report(board, fb.status)


def test_timer_counts_in_range(board, clock):
    ticks = []
    for _ in range(5):
        ticks.append(board.read(clock.now_ns(), period(board)).timer_ticks)
        wait_ns(clock, period(board))
    assert all(0 <= t < 1 << TIMER_BITS for t in ticks)
    if not board.port.needs_wall_clock:     # virtual time: exactly the elapsed ticks
        rate = board.port.timer_hz * period(board) // 1_000_000_000
        assert all((b - a) % (1 << TIMER_BITS) == rate for a, b in zip(ticks, ticks[1:]))


def test_deactivate_and_close_drive_zero(board, clock):
    board.activate()
    cmd = Command()
    cmd.force_n[:] = 200.0
    cycle(board, clock, cmd, 2)
    board.deactivate(clock.now_ns())
    fb = board.read(clock.now_ns(), period(board))
    assert np.all(fb.dac_v == 0.0) and fb.amp_enabled == 0
    board.activate()                             # outputs on again, then close from ACTIVE
    fb = cycle(board, clock, cmd, 2)
    assert np.all(fb.dac_v[:6] != 0.0)
    port, closes = board.port, []
    port_close = port.close
    port.close = lambda: (closes.append(clock.now_ns()), port_close())[1]
    board.close()
    board.close()
    assert board.state is BoardState.CLOSED and len(closes) == 1   # released, once
    assert board.read(clock.now_ns(), period(board)).status & Status.NOT_READY
    assert board.write(clock.now_ns(), period(board), cmd) & Status.NOT_READY
    raw = RawInputs()
    if port.read_inputs(clock.now_ns(), raw):   # a port that still answers after close
        assert not raw.dac_readback_codes.any() and raw.amp_enabled == 0, \
            "close() left outputs on the pins"
