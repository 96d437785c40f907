"""The loop's timing figures: per-tick lateness and compute time in HdrHistograms
(``shared.latency``)."""

from __future__ import annotations

from shared.latency import Quantiles, new_histogram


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
