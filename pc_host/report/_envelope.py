"""Decimation for the figures: a series of any length drawn with at most a few thousand
points and no peak lost.

``envelope(t, y)`` splits the samples into ``buckets`` runs of equal count and keeps, for
each, its minimum and its maximum at the run's middle time (NaN ignored; a run all NaN gives
NaN, a gap in the line): drawn as a line, each run is a vertical stroke from its minimum to
its maximum, what the full series draws at a figure's resolution (an 11 inch axis at 110
dpi is about 1200 pixels: two points a pixel). Series no longer than ``2 * buckets`` come
back as they are.
"""

from __future__ import annotations

import warnings

import numpy as np

BUCKETS = 1500


def envelope(t: np.ndarray, y: np.ndarray, buckets: int = BUCKETS
             ) -> tuple[np.ndarray, np.ndarray]:
    """(t', y') for plotting: ``t`` (n,), ``y`` (n,) or (n, k) -> at most 2 ``buckets``
    rows of min and max per run (module docstring)."""
    t, y = np.asarray(t), np.asarray(y)
    n = len(t)
    if n <= 2 * buckets:
        return t, y
    starts = np.unique(np.linspace(0, n, buckets + 1).astype(np.int64)[:-1])
    ends = np.append(starts[1:], n)
    mid = t[(starts + ends - 1) // 2]
    with warnings.catch_warnings():      # fmin/fmax give NaN for an all-NaN run, as wanted
        warnings.simplefilter("ignore", RuntimeWarning)
        lo = np.fmin.reduceat(y, starts, axis=0)
        hi = np.fmax.reduceat(y, starts, axis=0)
    t_out = np.repeat(mid, 2)
    y_out = np.empty((2 * len(starts),) + y.shape[1:], dtype=np.result_type(y, float))
    y_out[0::2], y_out[1::2] = lo, hi
    return t_out, y_out
