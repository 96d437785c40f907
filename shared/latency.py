"""Latency histograms for both processes: HdrHistogram (the ``hdrhistogram`` package) and the
quantiles every report prints.

HdrHistogram records a value in under a microsecond with a fixed footprint and 3 significant
digits from 1 ns to 60 s: quantiles (p50, p99, p99.9) and the max of millions of ticks
without keeping them, nothing allocated after construction. Values are non-negative
integers (ns, or ticks).
"""

from __future__ import annotations

from dataclasses import dataclass

from hdrh.histogram import HdrHistogram

from shared.clock import WallClock, seconds_to_ticks

HIGHEST = 60_000_000_000
QUANTILES = (50.0, 99.0, 99.9)


def new_histogram(highest: int = HIGHEST) -> HdrHistogram:
    """A histogram of 0 .. ``highest`` (default 60 s in ns) at 3 significant digits."""
    return HdrHistogram(1, highest, 3)


@dataclass(frozen=True)
class Quantiles:
    """p50, p99, p99.9 and max of one histogram (0 when empty); ``count`` values."""

    p50: int
    p99: int
    p999: int
    max: int
    count: int

    @classmethod
    def of(cls, h: HdrHistogram) -> Quantiles:
        if h.get_total_count() == 0:
            return cls(0, 0, 0, 0, 0)
        p50, p99, p999 = (h.get_value_at_percentile(q) for q in QUANTILES)
        return cls(p50, p99, p999, h.get_max_value(), h.get_total_count())

    def as_dict(self) -> dict:
        """count, p50, p99 and max as plain ints (for a status message or a report)."""
        return {"count": self.count, "p50": self.p50, "p99": self.p99, "max": self.max}

    def line(self, what: str) -> str:
        """``what  p50 .. us  p99 .. us  p99.9 .. us  max .. us`` for values in ns."""
        us = [v / 1000 for v in (self.p50, self.p99, self.p999, self.max)]
        return (f"{what:<9} p50 {us[0]:8.1f} us  p99 {us[1]:8.1f} us  p99.9 {us[2]:8.1f} us  "
                f"max {us[3]:9.1f} us")


@dataclass(frozen=True)
class Floor:
    """What a bare paced loop (no work, the servo's pacing) saw: the machine's floor, beside
    which every loop timing is judged. ``overruns``: deadlines missed (a wake-up a whole
    period late or more skips them, as the servo loop does); ``gaps_1ms``/``gaps_10ms``:
    wake-ups at least 1 ms / 10 ms late."""

    seconds: float
    ticks: int
    lateness: Quantiles
    overruns: int
    gaps_1ms: int
    gaps_10ms: int

    def as_dict(self) -> dict:
        return {"seconds": self.seconds, "ticks": self.ticks,
                "lateness_ns": self.lateness.as_dict(), "overruns": self.overruns,
                "gaps_over_1ms": self.gaps_1ms, "gaps_over_10ms": self.gaps_10ms}

    def line(self) -> str:
        return (f"floor: a bare loop of {self.ticks} ticks ({self.seconds:g} s): "
                f"{self.overruns} deadlines missed, {self.gaps_1ms} wake-ups >= 1 ms late, "
                f"{self.gaps_10ms} >= 10 ms, worst {self.lateness.max / 1e6:.2f} ms\n"
                + self.lateness.line("  lateness"))


def measure_floor(seconds: float, period_ns: int, clock=None) -> Floor:
    """Run a bare loop for ``seconds`` on ``clock`` (default a WallClock): sleep to each
    absolute deadline (then spin its last part, as the servo does), record the lateness,
    skip missed deadlines. Bounded: ``seconds / period`` wake-ups at most."""
    clock = clock or WallClock()
    hist, overruns, gaps_1ms, gaps_10ms = new_histogram(), 0, 0, 0
    n = max(0, seconds_to_ticks(seconds, period_ns))
    deadline = clock.now_ns()
    for _ in range(n):
        deadline += period_ns
        late = clock.sleep_until_ns(deadline)
        if late >= period_ns:
            missed = late // period_ns
            overruns += missed
            deadline += missed * period_ns
        gaps_1ms += late >= 1_000_000
        gaps_10ms += late >= 10_000_000
        hist.record_value(max(late, 1))
    return Floor(seconds, n, Quantiles.of(hist), overruns, gaps_1ms, gaps_10ms)
