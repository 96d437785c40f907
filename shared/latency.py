"""Latency histograms for both processes: HdrHistogram (the ``hdrhistogram`` package), a
compiled recorder of the same layout for the 1 ms loops, and the quantiles every report
prints.

HdrHistogram keeps a fixed footprint and 3 significant digits from 1 ns to 60 s: quantiles
(p50, p99, p99.9) and the max of millions of ticks without keeping them. Values are
non-negative integers (ns, or ticks). Its ``record_value`` is pure Python (about 1 us hot,
2-4x that in a paced loop); :class:`Recorder` records into an int64 array laid out exactly as
``new_histogram()``'s counts, one compiled call a record (two values in one call for the
servo tick), and builds the HdrHistogram when it is read, with identical counts, total, min
and max, so every quantile is the one hdrh gives for the same values.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from functools import partial

import numpy as np
from hdrh.histogram import HdrHistogram

from shared._hdr_kernels import (  # noqa: F401  (re-exported: the recorder's layout)
    COUNTS,
    COUNTS_LEN,
    HALF_BITS,
    HIGHEST,
    MAX,
    MIN,
    ROW,
    SUB_BUCKET_BITS,
    TOTAL,
    record_into,
    record_lateness_into,
    record_pair_into,
    record_values_into,
)
from shared.clock import WallClock, seconds_to_ticks
from shared.host_steal import HOST_GAP_NS

QUANTILES = (50.0, 99.0, 99.9)
_EMPTY_MIN = sys.maxsize                         # hdrh's min of an empty histogram


def new_histogram(highest: int = HIGHEST) -> HdrHistogram:
    """A histogram of 0 .. ``highest`` (default 60 s in ns) at 3 significant digits."""
    return HdrHistogram(1, highest, 3)


def new_rows(n: int = 1) -> np.ndarray:
    """``n`` empty recorder rows, int64 (n, ROW)."""
    rows = np.zeros((n, ROW), np.int64)
    rows[:, MIN] = _EMPTY_MIN
    return rows


def record_counts(h: HdrHistogram, values, counts) -> None:
    """Record each of ``values`` ``counts`` times into ``h`` (int arrays of one shape); values
    are clamped to 0 .. ``h``'s highest trackable value (hdrh would drop them)."""
    v = np.clip(np.asarray(values, dtype=np.int64), 0, h.highest_trackable_value)
    for value, count in zip(v.tolist(), np.asarray(counts, dtype=np.int64).tolist()):
        h.record_value(value, count)


def record_all(h: HdrHistogram, values) -> None:
    """Record every one of ``values`` (an int array) into ``h``: one hdrh call per distinct
    value; clamped as :func:`record_counts` does."""
    distinct, counts = np.unique(np.asarray(values, dtype=np.int64), return_counts=True)
    record_counts(h, distinct, counts)


def histogram_of(row: np.ndarray) -> HdrHistogram:
    """The HdrHistogram of a recorder row: the same counts, total, min and max as hdrh
    recording the same (clamped) values, so the same quantiles.

    The row's counts are copied into hdrh's counts array (its own ctypes buffer, the same
    layout) and its totals set: about 0.1 ms, where one ``record_value`` a bin took 4 ms
    for the 4000 bins of a servo run's compute times."""
    h = new_histogram()
    counts = np.ctypeslib.as_array(h.counts)
    if counts.shape != (COUNTS_LEN,) or counts.dtype.itemsize != 8:
        raise RuntimeError(f"hdrh's counts array is {counts.dtype}{counts.shape}: expected "
                           f"{COUNTS_LEN} 64-bit counters (another hdrh version?)")
    counts[:] = row[COUNTS:]
    h.total_count, h.min_value, h.max_value = (int(x) for x in row[[TOTAL, MIN, MAX]])
    return h


class Recorder:
    """One latency histogram recorded by a compiled call: ``record(value)`` (ns; below 1 as
    1, above 60 s as 60 s; allocates nothing, never raises), ``histogram()`` the hdrh
    HdrHistogram of what was recorded (built on each call: for reports, not a loop)."""

    def __init__(self) -> None:
        self.row = new_rows(1)[0]
        self.record = partial(record_into, self.row)   # no Python frame between: hot path

    @property
    def count(self) -> int:
        return int(self.row[TOTAL])

    def histogram(self) -> HdrHistogram:
        return histogram_of(self.row)


@dataclass(frozen=True)
class Quantiles:
    """p50, p99, p99.9 and max of one histogram (0 when empty); ``count`` values."""

    p50: int
    p99: int
    p999: int
    max: int
    count: int

    @classmethod
    def of(cls, h: HdrHistogram | Recorder) -> Quantiles:
        if isinstance(h, Recorder):
            h = h.histogram()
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
    wake-ups at least 1 ms / 10 ms late; ``host_gaps``: wake-ups at least
    ``shared.host_steal.HOST_GAP_NS`` late (the host's, on the VMs) and ``host_missed``
    the deadlines they skipped (of ``overruns``)."""

    seconds: float
    ticks: int
    lateness: Quantiles
    overruns: int
    gaps_1ms: int
    gaps_10ms: int
    host_gaps: int = 0
    host_missed: int = 0

    def as_dict(self) -> dict:
        return {"seconds": self.seconds, "ticks": self.ticks,
                "lateness_ns": self.lateness.as_dict(), "overruns": self.overruns,
                "gaps_over_1ms": self.gaps_1ms, "gaps_over_10ms": self.gaps_10ms,
                "host_gaps": self.host_gaps, "host_missed": self.host_missed}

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
    hist, overruns, gaps_1ms, gaps_10ms, host_gaps, host_missed = Recorder(), 0, 0, 0, 0, 0
    record = hist.record
    n = max(0, seconds_to_ticks(seconds, period_ns))
    deadline = clock.now_ns()
    for _ in range(n):
        deadline += period_ns
        late = clock.sleep_until_ns(deadline)
        if late >= period_ns:
            missed = late // period_ns
            overruns += missed
            deadline += missed * period_ns
            if late >= HOST_GAP_NS:
                host_gaps += 1
                host_missed += missed
        gaps_1ms += late >= 1_000_000
        gaps_10ms += late >= 10_000_000
        record(late)
    return Floor(seconds, n, Quantiles.of(hist), overruns, gaps_1ms, gaps_10ms, host_gaps,
                 host_missed)


def rate_ratio(k_a: int, k_b: int, confidence: float = 0.95,
               exposure: float = 1.0) -> tuple[float, float, float]:
    """The ratio of two Poisson rates (``k_a`` events over a time ``exposure`` times the
    time of ``k_b``'s; 1: equal times), with its exact interval: given k_a + k_b events,
    k_a is binomial with p = r e / (1 + r e) (Clopper-Pearson on p, mapped to r). (ratio,
    low, high); inf where unbounded. Stalls of a loop (wake-ups >= 1 ms late) are roughly
    Poisson events: their rate ratio to a bare loop's says whether the loop or the machine
    made them (scripts/bench_servo.py, spm soak)."""
    from scipy.stats import beta

    n, alpha = k_a + k_b, 1.0 - confidence
    if n == 0:
        return float("nan"), 0.0, float("inf")
    p_lo = beta.ppf(alpha / 2, k_a, n - k_a + 1) if k_a > 0 else 0.0
    p_hi = beta.ppf(1 - alpha / 2, k_a + 1, n - k_a) if k_a < n else 1.0
    lo, hi = (p / (1.0 - p) / exposure if p < 1.0 else float("inf") for p in (p_lo, p_hi))
    return (k_a / k_b / exposure if k_b else float("inf")), lo, hi
