"""The last second of ticks: a ring of the few telemetry columns the dashboard summarises.

Rows arrive in tick order, in batches (the telemetry ring's drain, or a zenoh batch); each
batch is copied into the ring in at most two slices, so that neither keeping nor summarising
loops over rows in Python. The window is by tick number, not by row count: rows older than
``ticks`` ticks before the latest one are left out even when a gap (lost telemetry) means
fewer rows than that arrived since.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from shared.records import N_LEGS


@dataclass(frozen=True)
class WindowStats:
    """Summary of the window. Lateness in ns; errors in m, forces in N and |s| in m/s, shape
    (6,) by leg index 0..5; model age -1 when every tick used the start model; ``rows`` in
    the window (0: the other fields are zeros)."""

    rows: int
    lateness_p99_ns: int
    lateness_max_ns: int
    model_age_max_ticks: int
    fifo_min: int
    e_max_m: np.ndarray
    u_peak_n: np.ndarray
    u_request_peak_n: np.ndarray
    s_max_mps: np.ndarray


class TickWindow:
    """The last ``ticks`` ticks (at least one) of lateness, model age, FIFO level, |e|, |u|,
    the law's |u| before the limit and |s|."""

    def __init__(self, ticks: int):
        if ticks < 1:
            raise ValueError(f"tick window: found {ticks} ticks, expected at least 1")
        self.size = int(ticks)
        n = self.size
        self._tick = np.full(n, np.iinfo(np.int64).min, np.int64)   # empty slots never match
        self._late = np.zeros(n, np.int64)
        self._age = np.zeros(n, np.int64)
        self._fifo = np.zeros(n, np.int64)
        self._e = np.zeros((n, N_LEGS))
        self._u = np.zeros((n, N_LEGS))
        self._ureq = np.zeros((n, N_LEGS))
        self._s = np.zeros((n, N_LEGS))
        self._next = 0              # slot the next row goes to
        self.latest_tick: int | None = None

    def clear(self) -> None:
        self._tick[:] = np.iinfo(np.int64).min
        self._next = 0
        self.latest_tick = None

    def add(self, rows: np.ndarray) -> None:
        """rows: TELEMETRY rows (1-d) in tick order; only the last ``size`` are kept."""
        rows = rows[-self.size:]
        n = rows.size
        if n == 0:
            return
        fb, st = rows["feedback"], rows["status"]
        columns = ((self._tick, fb["tick"]), (self._late, st["lateness_ns"]),
                   # the start model (model_tick -1) has no age: -1, below any real one
                   (self._age, np.where(st["model_tick"] >= 0, st["model_age_ticks"], -1)),
                   (self._fifo, st["fifo_level"]),
                   (self._e, np.abs(fb["e_m"])), (self._u, np.abs(fb["u_n"])),
                   (self._ureq, np.abs(rows["u_request_n"])), (self._s, np.abs(fb["s_mps"])))
        first = min(n, self.size - self._next)      # up to the ring's end, then from 0
        for ring, values in columns:
            ring[self._next:self._next + first] = values[:first]
            ring[:n - first] = values[first:]
        self._next = (self._next + n) % self.size
        self.latest_tick = int(fb["tick"][-1])

    def stats(self) -> WindowStats:
        if self.latest_tick is None:
            zero = np.zeros(N_LEGS)
            return WindowStats(0, 0, 0, 0, 0, zero, zero, zero, zero)
        inside = self._tick > self.latest_tick - self.size
        late = self._late[inside]
        return WindowStats(
            rows=int(inside.sum()),
            lateness_p99_ns=int(np.percentile(late, 99, method="higher")),
            lateness_max_ns=int(late.max()),
            model_age_max_ticks=int(self._age[inside].max()),
            fifo_min=int(self._fifo[inside].min()),
            e_max_m=self._e[inside].max(axis=0),
            u_peak_n=self._u[inside].max(axis=0),
            u_request_peak_n=self._ureq[inside].max(axis=0),
            s_max_mps=self._s[inside].max(axis=0))
