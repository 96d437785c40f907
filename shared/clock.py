"""Clocks in integer nanoseconds: the monotonic clock, sleeps to absolute deadlines, and a
virtual clock for lock-step runs. Imports nothing of the project.

Loops take a clock object instead of reading time themselves (rich's ``Console(get_time=...)``
pattern): ``WallClock()`` in real time, ``VirtualClock()`` in lock-step, both with
``now_ns()`` and ``sleep_until_ns(deadline_ns)``. A periodic loop sleeps to absolute
deadlines (``deadline += period_ns``), so lateness does not accumulate, and counts overruns
from the lateness ``sleep_until_ns`` returns.
"""

from __future__ import annotations

import time
from typing import Protocol

# Sleeping wakes up late by the timer slack and the scheduler's latency (50-100 us on a
# desktop kernel, more on a VM), so the last part of a wait is spun. Not all of it: a
# SCHED_FIFO task that spins for long is throttled (sched_rt_runtime_us: 50 ms a second).
DEFAULT_SPIN_NS = 200_000
NS_PER_S = 1_000_000_000


def seconds_to_ns(seconds: float) -> int:
    """A duration in seconds (a config key's ``_s``) as integer ns, rounded to the nearest."""
    return round(seconds * NS_PER_S)


def seconds_to_ticks(seconds: float, period_ns: int) -> int:
    """A duration in seconds as a whole number of servo periods (``period_ns``), rounded."""
    return round(seconds * NS_PER_S / period_ns)


def now_ns() -> int:
    """The monotonic clock (CLOCK_MONOTONIC on Linux, through ``time.perf_counter_ns``), ns.

    System-wide, so two processes can compare their readings; it never jumps with the date.
    """
    return time.perf_counter_ns()


def sleep_until_ns(deadline_ns: int, spin_ns: int = DEFAULT_SPIN_NS) -> int:
    """Return at or after ``deadline_ns`` (on ``now_ns``): sleep until ``spin_ns`` before it,
    then spin. Returns the lateness, ns (>= 0: now_ns() at return minus the deadline; a
    deadline already past returns at once with how late it is). Raises nothing of its own.
    """
    remaining = deadline_ns - now_ns()
    if remaining > spin_ns:
        time.sleep((remaining - max(spin_ns, 0)) * 1e-9)
    t = now_ns()
    while t < deadline_ns:
        t = now_ns()
    return t - deadline_ns


class Clock(Protocol):
    """What a loop needs of a clock."""

    def now_ns(self) -> int: ...

    def sleep_until_ns(self, deadline_ns: int) -> int: ...


class WallClock:
    """The monotonic clock as an object: ``now_ns()`` and ``sleep_until_ns(deadline_ns)``
    (sleep, then spin the last ``spin_ns``)."""

    def __init__(self, spin_ns: int = DEFAULT_SPIN_NS) -> None:
        self.spin_ns = int(spin_ns)

    @staticmethod
    def now_ns() -> int:
        return now_ns()

    def sleep_until_ns(self, deadline_ns: int) -> int:
        """As :func:`sleep_until_ns`: returns the lateness, ns (>= 0)."""
        return sleep_until_ns(deadline_ns, self.spin_ns)


class VirtualClock:
    """Time that passes only when told: ``sleep_until_ns`` jumps to the deadline at once.

    For lock-step runs and tests: deterministic and faster than real time. Time never goes
    back: a deadline already past leaves it where it is (and reports the lateness).
    """

    def __init__(self, start_ns: int = 0) -> None:
        self.t_ns = int(start_ns)

    def now_ns(self) -> int:
        return self.t_ns

    def sleep_until_ns(self, deadline_ns: int) -> int:
        """Advance to ``deadline_ns`` if it is ahead; returns the lateness, ns (>= 0)."""
        if deadline_ns >= self.t_ns:
            self.t_ns = int(deadline_ns)
            return 0
        return self.t_ns - int(deadline_ns)

    def advance(self, dt_ns: int) -> int:
        """Let ``dt_ns`` (>= 0) pass; returns the new time, ns."""
        if dt_ns < 0:
            raise ValueError(f"VirtualClock.advance: found dt_ns = {dt_ns}, expected >= 0 "
                             "(time does not go back)")
        self.t_ns += int(dt_ns)
        return self.t_ns
