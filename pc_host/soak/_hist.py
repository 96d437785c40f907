"""The soak's histograms: shared.latency's recorder rows filled from arrays of a batch, the
lateness corrected for coordinated omission, and the HdrHistogram interval log.

A row is ``shared.latency``'s (int64 (ROW,), HdrHistogram(1, 60 s, 3)'s counts layout);
each value goes through ``shared.latency.record_into``, the one definition of that layout.
Coordinated omission: the DSP loop skips the deadlines a late wake-up missed (docs/servo.md),
so a stall of L ns logs one tick late by L; the ticks it never served would have been late
by L - P, L - 2P, ... (P the period). ``record_lateness_into`` records those too (as
HdrHistogram's ``record_corrected_value`` does, down to the last skipped deadline), so the
quantiles count every period the stall covered.
"""

from __future__ import annotations

import numpy as np

from shared.latency import histogram_of, new_rows, record_lateness_into, record_values_into

# The batch's compiled loops (record_values_into, record_lateness_into) live with the
# recorder they fill (shared._hdr_kernels, a kernel source: cached on disk); here, with
# cache=False, they compiled at every import of pc_host.soak, which every spm command's
# parser makes ("compiling kernels" said at each start, 0.3-1.5 s).


def empty_row() -> np.ndarray:
    """One empty recorder row (int64 (ROW,))."""
    return new_rows(1)[0]


def as_int64(values) -> np.ndarray:
    return np.ascontiguousarray(values, dtype=np.int64)


def warm_up() -> None:
    """Compile both kernels (about a second, once a process): before the 1 ms work starts."""
    row = empty_row()
    record_values_into(row, as_int64([1]))
    record_lateness_into(row, as_int64([1]), 1)


def quantiles_of(row: np.ndarray, quantiles=(50.0, 99.0, 99.9, 99.99)) -> dict:
    """count, p50 .. p99.99 (keys ``p50``, ``p99``, ``p99.9``, ``p99.99``), min, max of a
    row; None values when it is empty."""
    h = histogram_of(row)
    n = h.get_total_count()
    out = {"count": int(n)}
    for q in quantiles:
        out[f"p{q:g}"] = int(h.get_value_at_percentile(q)) if n else None
    out["min"] = int(h.get_min_value()) if n else None
    out["max"] = int(h.get_max_value()) if n else None
    return out


def at_least(row: np.ndarray, value: int) -> int:
    """Values recorded in ``row`` at ``value`` or above (to its 3 significant digits)."""
    h = histogram_of(row)
    return sum(it.count_at_value_iterated_to for it in h.get_recorded_iterator()
               if h.get_highest_equivalent_value(it.value_iterated_to) >= value)


class IntervalLog:
    """One HdrHistogram interval log (the ``hdrhistogram`` package's HistogramLogWriter,
    the format HdrHistogram's own tools plot): ``write(row, start_s, end_s)`` one interval's
    histogram (times in s since the soak began), ``close()``."""

    def __init__(self, path, what: str, start_unix_s: float):
        from hdrh.log import HistogramLogWriter

        self._file = open(path, "w", encoding="utf-8")
        self._writer = HistogramLogWriter(self._file)
        self._writer.output_comment(f"[{what}, ns; spm soak]")
        self._writer.output_log_format_version()
        self._writer.output_comment(f"[StartTime: {start_unix_s:.3f} (seconds since epoch)]")
        self._writer.output_legend()

    def write(self, row: np.ndarray, start_s: float, end_s: float) -> None:
        h = histogram_of(row)
        if h.get_total_count():
            self._writer.output_interval_histogram(h, start_s, max(end_s, start_s + 1e-3),
                                                   max_value_unit_ratio=1e6)
            self._file.flush()

    def close(self) -> None:
        if not self._file.closed:
            self._file.close()
