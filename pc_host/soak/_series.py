"""Per-interval aggregates over a run of any length in a fixed footprint.

``IntervalSeries`` keeps one row per interval (a numpy structured array of ``capacity``
rows, allocated once). When it is full, neighbouring rows are merged in pairs (maxima by
max, minima by min, counts and sums added, samples of the later row kept) and the interval
doubles: an 8 h soak and a 1 min one both end with at most ``capacity`` points, no peak lost.
"""

from __future__ import annotations

import numpy as np

# Each field: (name, dtype, how two neighbouring intervals merge).
FIELDS = (
    ("start_s", np.float64, "first"),          # s since the soak began
    ("end_s", np.float64, "last"),
    ("ticks", np.int64, "sum"),                # DSP ticks logged in the interval
    ("lateness_max_ns", np.int64, "max"),
    ("exec_max_ns", np.int64, "max"),          # DSP compute (read -> write)
    ("pc_compute_max_ns", np.int64, "max"),    # the PC's model cycle (dynamics.compute_ns)
    ("model_age_max_ticks", np.int64, "max"),
    ("fifo_min", np.int64, "min"),             # setpoint FIFO fill, RUNNING ticks (-1: none)
    ("overruns", np.int64, "sum"),             # deadlines missed
    ("stalls", np.int64, "sum"),               # wake-ups >= 1 ms late
    ("error_sq_sum_m2", np.float64, "sum"),    # tracking error from the truth, legs summed
    ("error_n", np.int64, "sum"),
    ("error_max_m", np.float64, "max"),
    ("dsp_rss_b", np.int64, "last"),           # resources sampled at the interval's end
    ("pc_rss_b", np.int64, "last"),
    ("dsp_fds", np.int64, "last"),
    ("pc_fds", np.int64, "last"),
    ("dsp_cpu_s", np.float64, "last"),         # CPU time so far (user + system), s
    ("pc_cpu_s", np.float64, "last"),
    ("pc_heap_b", np.int64, "last"),           # the PC's malloc in use (_resources.heap_in_use_b)
)
DTYPE = np.dtype([(name, dt) for name, dt, _ in FIELDS])
_EMPTY = {"max": -1, "min": -1, "sum": 0, "first": 0, "last": -1}


def empty_interval() -> np.ndarray:
    """One interval's row with nothing recorded (maxima and samples -1, sums 0)."""
    row = np.zeros((), DTYPE)
    for name, _, how in FIELDS:
        row[name] = _EMPTY[how]
    return row


def _merge(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rows ``a`` and ``b`` (equal shapes, b the later) merged field by field."""
    out = np.empty(a.shape, DTYPE)
    for name, _, how in FIELDS:
        x, y = a[name], b[name]
        if how == "sum":
            out[name] = x + y
        elif how == "max":
            out[name] = np.maximum(x, y)
        elif how == "min":          # -1 is "none": the other's value then
            out[name] = np.where(x < 0, y, np.where(y < 0, x, np.minimum(x, y)))
        elif how == "first":
            out[name] = x
        else:                       # last: the later sample, unless it has none
            out[name] = np.where(y < 0, x, y)
    return out


class IntervalSeries:
    """``append(row)`` one closed base interval; ``rows`` the intervals so far (a copy): each
    spans ``2 ** merges`` base intervals (the last one possibly fewer)."""

    def __init__(self, capacity: int = 1024):
        if capacity < 2 or capacity % 2:
            raise ValueError(f"IntervalSeries capacity: found {capacity}, expected an even "
                             "number >= 2")
        self._rows = np.zeros(capacity, DTYPE)
        self.n = 0
        self.merges = 0          # times the series halved
        self._pending = empty_interval()
        self._pending_n = 0      # base intervals merged into _pending

    @property
    def rows(self) -> np.ndarray:
        rows = self._rows[:self.n]
        if self._pending_n:
            rows = np.concatenate([rows, self._pending.reshape(1)])
        return rows

    def append(self, row: np.ndarray) -> None:
        self._pending = row.copy() if not self._pending_n else _merge(self._pending, row)
        self._pending_n += 1
        if self._pending_n < 2 ** self.merges:
            return
        if self.n == len(self._rows):
            half = self.n // 2
            self._rows[:half] = _merge(self._rows[0:self.n:2], self._rows[1:self.n:2])
            self.n = half
            self.merges += 1
            if self._pending_n < 2 ** self.merges:
                return           # the pending row now waits for a partner of its new width
        self._rows[self.n] = self._pending
        self.n += 1
        self._pending_n = 0
