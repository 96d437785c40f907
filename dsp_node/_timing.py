"""The loop's timing figures: per-tick lateness and compute time in HdrHistograms.

HdrHistogram (the ``hdrhistogram`` package) records a value in under a microsecond with a
fixed footprint and 3 significant digits from 1 ns to 60 s: quantiles (p50, p99, p99.9) and
the max of millions of ticks without keeping them, nothing allocated after construction.
"""

from __future__ import annotations

from dataclasses import dataclass

from hdrh.histogram import HdrHistogram

_HIGHEST_NS = 60_000_000_000
QUANTILES = (50.0, 99.0, 99.9)


def new_histogram() -> HdrHistogram:
    """A histogram of 1 ns .. 60 s at 3 significant digits."""
    return HdrHistogram(1, _HIGHEST_NS, 3)


@dataclass(frozen=True)
class Quantiles:
    """p50, p99, p99.9 and max of one histogram, ns (0 when empty); ``count`` values."""

    p50_ns: int
    p99_ns: int
    p999_ns: int
    max_ns: int
    count: int

    @classmethod
    def of(cls, h: HdrHistogram) -> Quantiles:
        if h.get_total_count() == 0:
            return cls(0, 0, 0, 0, 0)
        p50, p99, p999 = (h.get_value_at_percentile(q) for q in QUANTILES)
        return cls(p50, p99, p999, h.get_max_value(), h.get_total_count())

    def line(self, what: str) -> str:
        us = [v / 1000 for v in (self.p50_ns, self.p99_ns, self.p999_ns, self.max_ns)]
        return (f"{what:<9} p50 {us[0]:8.1f} us  p99 {us[1]:8.1f} us  p99.9 {us[2]:8.1f} us  "
                f"max {us[3]:9.1f} us")


class LoopTiming:
    """Lateness (wake-up minus deadline) and compute (read -> write) of every tick, and the
    overruns: deadlines missed (a wake-up later than a whole period skips them)."""

    def __init__(self) -> None:
        self.lateness = new_histogram()
        self.compute = new_histogram()
        self.overruns = 0
        self.ticks = 0

    def record(self, lateness_ns: int, compute_ns: int) -> None:
        self.lateness.record_value(max(lateness_ns, 1))
        self.compute.record_value(max(compute_ns, 1))
        self.ticks += 1

    def summary(self) -> str:
        """The lines ``spm dsp`` prints when it stops."""
        return "\n".join([
            f"servo: {self.ticks} ticks served, {self.overruns} deadlines missed (overruns)",
            Quantiles.of(self.lateness).line("lateness"),
            Quantiles.of(self.compute).line("compute"),
        ])
