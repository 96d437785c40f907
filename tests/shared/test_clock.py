"""shared.clock: the virtual clock's semantics; the wall clock returns at or after its
deadline and reports the lateness (never how much: no timing asserts)."""

from __future__ import annotations

import pytest

from shared.clock import (
    DEFAULT_SPIN_NS,
    VirtualClock,
    WallClock,
    now_ns,
    seconds_to_ns,
    seconds_to_ticks,
    sleep_until_ns,
)


def test_virtual_clock_jumps_to_its_deadlines():
    clock = VirtualClock(1_000)
    assert clock.now_ns() == 1_000
    assert clock.sleep_until_ns(5_000) == 0 and clock.now_ns() == 5_000
    assert clock.sleep_until_ns(5_000) == 0 and clock.now_ns() == 5_000   # exactly now
    assert clock.advance(2_500) == 7_500 and clock.now_ns() == 7_500
    assert clock.sleep_until_ns(6_000) == 1_500                           # already past:
    assert clock.now_ns() == 7_500                                        # time stays
    assert VirtualClock().now_ns() == 0


def test_virtual_clock_does_not_go_back():
    clock = VirtualClock(10)
    with pytest.raises(ValueError, match="dt_ns = -1, expected >= 0"):
        clock.advance(-1)
    assert clock.now_ns() == 10


def test_a_periodic_loop_on_the_virtual_clock_has_exact_ticks():
    clock, period = VirtualClock(), 1_000_000
    deadline, ticks = clock.now_ns(), []
    for _ in range(5):
        ticks.append(clock.now_ns())
        deadline += period
        assert clock.sleep_until_ns(deadline) == 0
    assert ticks == [k * period for k in range(5)]


def test_now_ns_is_an_integer_that_never_goes_back():
    readings = [now_ns() for _ in range(1000)]
    assert all(isinstance(t, int) for t in readings)
    assert all(b >= a for a, b in zip(readings, readings[1:]))
    assert WallClock().now_ns() >= readings[-1]


@pytest.mark.parametrize("ahead_ns, spin_ns", [
    (3_000_000, DEFAULT_SPIN_NS),    # sleep, then spin
    (3_000_000, 0),                  # sleep only
    (300_000, 1_000_000),            # spin only: the deadline is within the spin part
])
def test_sleep_until_returns_at_or_after_the_deadline(ahead_ns, spin_ns):
    deadline = now_ns() + ahead_ns
    late = sleep_until_ns(deadline, spin_ns)
    after = now_ns()
    assert isinstance(late, int) and late >= 0
    assert after >= deadline and after - deadline >= late      # late is a reading at return


def test_a_deadline_in_the_past_returns_at_once_with_its_lateness():
    start = now_ns()
    late = WallClock().sleep_until_ns(start - 5_000_000)
    assert late >= 5_000_000 and late <= now_ns() - start + 5_000_000


def test_wall_clock_sleeps_like_the_function():
    clock = WallClock(spin_ns=50_000)
    deadline = clock.now_ns() + 1_000_000
    assert clock.sleep_until_ns(deadline) >= 0 and clock.now_ns() >= deadline


def test_seconds_become_ns_and_ticks_rounded_not_truncated():
    assert int(1.025 * 1e9) == 1_024_999_999            # why int() would lose a ns
    assert seconds_to_ns(1.025) == 1_025_000_000
    assert seconds_to_ns(0.0000000006) == 1 and seconds_to_ns(0) == 0
    assert seconds_to_ticks(0.05, 1_000_000) == 50
    assert seconds_to_ticks(0.0029, 1_000_000) == 3
