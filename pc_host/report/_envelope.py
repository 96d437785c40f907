"""Decimation for the figures: a series of any length drawn with at most a few thousand
points and no peak lost, built chunk by chunk.

``Envelope(n, buckets)`` takes the ``n`` samples of a series in order, in chunks of any size
(``add(t, y)``), splits them into ``buckets`` runs of equal count and keeps, for each, its
minimum and its maximum at the run's middle time (NaN ignored; a run all NaN gives NaN, a
gap in the line): drawn as a line, each run is a vertical stroke from its minimum to its
maximum, what the full series draws at a figure's resolution (the figures give one run a
pixel column of their axis). Series no longer than ``2 * buckets`` come back as they are.
Memory: 2 ``buckets`` rows, whatever ``n``. ``envelope(t, y)`` is the same of one chunk.
"""

from __future__ import annotations

import warnings

import numpy as np

BUCKETS = 1500


class Envelope:
    """The envelope of a series of ``n`` samples (each (k,) or scalar) added in order."""

    def __init__(self, n: int, buckets: int = BUCKETS, shape: tuple = ()):
        self.n, self.seen = int(n), 0
        self.raw = self.n <= 2 * buckets
        if self.raw:
            self._t, self._y = np.empty(self.n), np.empty((self.n, *shape))
            return
        self.starts = np.unique(np.linspace(0, self.n, buckets + 1).astype(np.int64)[:-1])
        ends = np.append(self.starts[1:], self.n)
        self._mid_pos = (self.starts + ends - 1) // 2
        self._mid = np.full(len(self.starts), np.nan)
        self._lo = np.full((len(self.starts), *shape), np.nan)
        self._hi = np.full((len(self.starts), *shape), np.nan)

    def add(self, t: np.ndarray, y: np.ndarray) -> None:
        """The next ``len(t)`` samples: times (m,), values (m,) or (m, k)."""
        a, m = self.seen, len(t)
        if self.seen + m > self.n:
            raise ValueError(f"Envelope: found {self.seen + m} samples, expected {self.n}")
        self.seen += m
        if not m:
            return
        if self.raw:
            self._t[a:a + m], self._y[a:a + m] = t, y
            return
        first = np.searchsorted(self.starts, a, side="right") - 1
        last = np.searchsorted(self.starts, a + m - 1, side="right") - 1
        ids = np.arange(first, last + 1)
        local = np.maximum(self.starts[ids] - a, 0)
        with warnings.catch_warnings():      # fmin/fmax give NaN for an all-NaN run, as wanted
            warnings.simplefilter("ignore", RuntimeWarning)
            self._lo[ids] = np.fmin(self._lo[ids], np.fmin.reduceat(y, local, axis=0))
            self._hi[ids] = np.fmax(self._hi[ids], np.fmax.reduceat(y, local, axis=0))
        mid = self._mid_pos[ids]
        here = (mid >= a) & (mid < a + m)
        self._mid[ids[here]] = np.asarray(t)[mid[here] - a]

    def result(self) -> tuple[np.ndarray, np.ndarray]:
        """(t', y') for plotting: at most 2 ``buckets`` rows, min then max of each run."""
        if self.seen != self.n:
            raise ValueError(f"Envelope: found {self.seen} samples, expected {self.n}")
        if self.raw:
            return self._t, self._y
        y_out = np.empty((2 * len(self.starts),) + self._lo.shape[1:])
        y_out[0::2], y_out[1::2] = self._lo, self._hi
        return np.repeat(self._mid, 2), y_out


def envelope(t: np.ndarray, y: np.ndarray, buckets: int = BUCKETS
             ) -> tuple[np.ndarray, np.ndarray]:
    """(t', y') for plotting: ``t`` (n,), ``y`` (n,) or (n, k) -> at most 2 ``buckets``
    rows of min and max per run (module docstring); short series as they are."""
    t, y = np.asarray(t), np.asarray(y)
    if len(t) <= 2 * buckets:
        return t, y
    env = Envelope(len(t), buckets, y.shape[1:])
    env.add(t, y)
    return env.result()
