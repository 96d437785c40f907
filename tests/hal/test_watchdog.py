"""hal's software watchdog and board timer, and the volts <-> code conversions (hal._port)."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from hal import (
    CODE_MAX,
    CODE_MIN,
    TIMER_BITS,
    VOLTS_PER_CODE,
    BoardTimer,
    SoftwareWatchdog,
    code_to_volts,
    codes_to_volts_into,
    volts_to_code,
    volts_to_codes_into,
)


def test_watchdog_is_disarmed_until_the_first_refresh():
    dog = SoftwareWatchdog(5_000)
    assert not dog.expired(10**12)
    assert dog.refresh(100) and dog.deadline_ns == 5_100


def test_watchdog_expires_exactly_on_its_deadline():
    dog = SoftwareWatchdog(5_000)
    dog.refresh(1_000)
    assert not dog.expired(5_999)
    assert dog.expired(6_000)             # exactly on the deadline: too late
    dog.refresh(5_999)                    # a refresh in time moves the deadline
    assert not dog.expired(10_998) and dog.expired(10_999)


def test_a_bite_latches_until_reset():
    dog = SoftwareWatchdog(5_000)
    dog.refresh(0)
    assert dog.expired(5_000)
    dog.bite()
    assert dog.bitten and not dog.expired(6_000)      # bitten once, not again
    assert not dog.refresh(6_000) and dog.deadline_ns == 5_000     # refresh ignored
    dog.reset()
    assert not dog.bitten and not dog.expired(10**9)  # disarmed again
    assert dog.refresh(7_000) and dog.expired(12_000)


def test_bad_settings_are_refused():
    with pytest.raises(ValueError, match="timeout_ns = 0"):
        SoftwareWatchdog(0)
    with pytest.raises(ValueError, match="hz = 0"):
        BoardTimer(0)


def test_board_timer_counts_whole_ticks_and_wraps():
    timer = BoardTimer(1_000_000)
    assert timer.ticks(0) == 0 and timer.ticks(999) == 0 and timer.ticks(1_000) == 1
    assert timer.ticks(1_000 * (1 << TIMER_BITS)) == 0
    assert timer.ticks(1_000 * ((1 << TIMER_BITS) + 5) + 999) == 5
    assert BoardTimer(10, bits=3).ticks(900_000_000) == 9 % 8


@pytest.mark.parametrize("volts, code", [
    (0.0, 0), (1.5, 307), (-1.5, -307), (VOLTS_PER_CODE * 0.49, 0), (VOLTS_PER_CODE * 0.51, 1),
    (10.0, CODE_MAX), (-10.0, CODE_MIN), (12.0, CODE_MAX), (-1e6, CODE_MIN),
])
def test_volts_to_code_rounds_and_limits(volts, code):
    assert volts_to_code(volts) == code
    out = np.zeros(1, dtype=np.int64)
    assert volts_to_codes_into(np.array([volts]), out, np.zeros(1))[0] == code


def test_codes_to_volts_and_back():
    codes = np.arange(CODE_MIN, CODE_MAX + 1, dtype=np.int64)
    volts = codes_to_volts_into(codes, np.zeros(codes.size))
    assert volts[0] == -10.0 and volts[-1] == pytest.approx(10.0 - VOLTS_PER_CODE)
    assert np.array_equal(code_to_volts(codes), volts)
    back = volts_to_codes_into(volts, np.zeros(codes.size, dtype=np.int64), volts.copy())
    assert np.array_equal(back, codes)
    assert code_to_volts(2047) == pytest.approx(10.0 * 2047 / 2048)


def test_the_into_forms_allocate_nothing():
    """No array of the data's size (8 kB here); numpy's scalar handling costs ~200 B."""
    volts, work = np.linspace(-11, 11, 1000), np.zeros(1000)
    codes = np.zeros(1000, dtype=np.int64)
    volts_to_codes_into(volts, codes, work)
    codes_to_volts_into(codes, work)
    tracemalloc.start()
    try:
        tracemalloc.reset_peak()
        before, _ = tracemalloc.get_traced_memory()
        for _ in range(100):
            volts_to_codes_into(volts, codes, work)
            codes_to_volts_into(codes, work)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak - before < 1024, f"{peak - before} bytes at once"
