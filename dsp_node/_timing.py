"""The loop's timing figures: per-tick lateness and compute time in HdrHistograms
(``shared.latency``), recorded by one compiled call a tick."""

from __future__ import annotations

from functools import partial

from hdrh.histogram import HdrHistogram

from shared.latency import TOTAL, Quantiles, histogram_of, new_rows, record_pair_into


class LoopTiming:
    """Lateness (wake-up minus deadline) and compute (read -> write) of every tick, and the
    overruns: deadlines missed (a wake-up later than a whole period skips them).

    ``record(lateness_ns, compute_ns)`` is one compiled call into two recorder rows (values
    below 1 ns as 1, above 60 s as 60 s; nothing allocated, never raises); ``lateness`` and
    ``compute`` build their HdrHistograms on each read (for reports, not the loop), ``ticks``
    is the number of records."""

    def __init__(self) -> None:
        self._rows = new_rows(2)               # lateness, compute
        self.record = partial(record_pair_into, self._rows)   # no Python frame: the tick's
        self.overruns = 0

    @property
    def ticks(self) -> int:
        return int(self._rows[0, TOTAL])

    @property
    def lateness(self) -> HdrHistogram:
        return histogram_of(self._rows[0])

    @property
    def compute(self) -> HdrHistogram:
        return histogram_of(self._rows[1])

    def summary(self) -> str:
        """The lines ``spm dsp`` prints when it stops."""
        return "\n".join([
            f"servo: {self.ticks} ticks served, {self.overruns} deadlines missed (overruns)",
            Quantiles.of(self.lateness).line("lateness"),
            Quantiles.of(self.compute).line("compute"),
        ])
