"""Latency histograms: hdrhistogram's when it is installed, else a numpy log-bucket one.

``new_histogram()`` is the one place that chooses; both answer ``record_value(v)``,
``get_value_at_percentile(p)``, ``get_total_count()`` and ``get_max_value()`` (values are
non-negative integers, e.g. ns or ticks).
"""

from __future__ import annotations

import importlib.util
import math

import numpy as np

HIGHEST = 10**10        # 10 s in ns: anything above is counted at the top
_PER_OCTAVE = 32        # buckets per doubling: values within about 2 %


class LogHistogram:
    """Counts in logarithmic buckets (0 and 1 exact, then 32 per octave) up to ``highest``."""

    def __init__(self, highest: int = HIGHEST):
        self.highest = int(highest)
        self._counts = np.zeros(self._bucket(self.highest) + 1, np.int64)
        self._max = 0

    @staticmethod
    def _bucket(v: int) -> int:
        return int(v) if v < 2 else 2 + int(math.log2(v) * _PER_OCTAVE)

    @staticmethod
    def _value(b: int) -> int:
        return b if b < 2 else int(round(2.0 ** ((b - 2 + 0.5) / _PER_OCTAVE)))

    def record_value(self, v: int) -> bool:
        v = min(max(int(v), 0), self.highest)
        self._counts[self._bucket(v)] += 1
        self._max = max(self._max, v)
        return True

    def get_total_count(self) -> int:
        return int(self._counts.sum())

    def get_max_value(self) -> int:
        return self._max

    def get_value_at_percentile(self, percentile: float) -> int:
        total = self.get_total_count()
        if total == 0:
            return 0
        rank = max(1, math.ceil(percentile / 100.0 * total))
        b = int(np.searchsorted(np.cumsum(self._counts), rank))
        return min(self._value(b), self._max)


def new_histogram(highest: int = HIGHEST):
    """A histogram of non-negative integers up to ``highest`` (3 significant figures with
    hdrhistogram)."""
    if importlib.util.find_spec("hdrh") is not None:
        from hdrh.histogram import HdrHistogram
        return HdrHistogram(1, highest, 3)
    return LogHistogram(highest)


def summary(h) -> dict:
    """count, p50, p99 and max of a histogram (plain ints, for the status and the report)."""
    return {"count": h.get_total_count(), "p50": h.get_value_at_percentile(50.0),
            "p99": h.get_value_at_percentile(99.0), "max": h.get_max_value()}
