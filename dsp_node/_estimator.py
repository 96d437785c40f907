"""Leg-rate estimators on the quantised leg lengths (2.08 um a count at 1 kHz).

Plain differencing, (l_k - l_k-1) / dt, has half a period of lag but turns one count of
quantisation into 2.08 mm/s of rate noise. A low-pass filter on it trades that noise for lag,
and lag is what hurts: eq. (9) multiplies the rate error by lambda m_jj (60 rad/s x ~17 kg),
so a few milliseconds of lag can triple the tracking error (tests/dsp_node/test_estimator.py
measures both). The tracking observer here (an alpha-beta filter, i.e. a second-order
observer on the position) filters the noise and, fed the desired acceleration l_dd_d, has no
lag on a leg that follows its trajectory: only the acceleration the law does not plan (the
tracking error's own) is seen late.

Both work in place on preallocated (6,) arrays; nothing allocates per tick.
"""

from __future__ import annotations

import math

import numpy as np

from dsp_node._kernels import observer_update
from shared.config import observer_gains
from shared.records import N_LEGS


class TrackingObserver:
    """Second-order tracking observer of leg length and rate, critically damped.

    Per tick, with dt the time since the last update and a the acceleration fed forward:
    predict ``x += v dt + a dt^2 / 2``, ``v += a dt``; correct with the residual
    ``r = l - x``: ``x += alpha r``, ``v += beta r / dt``. Both error poles sit at
    ``exp(-omega dt)`` (omega = 2 pi bandwidth_hz): alpha = 1 - p^2, beta = (1 - p)^2.

    ``rate_mps`` (6,) and ``length_m`` (6,) are the estimates, m/s and m; ``alpha`` and
    ``beta`` the gains of the last step (set by ``advance``; plain attributes: the servo's
    fused tick reads them every tick).
    """

    def __init__(self, bandwidth_hz: float, period_ns: int):
        if not bandwidth_hz > 0 or bandwidth_hz * 5 * period_ns * 1e-9 > 1:
            raise ValueError(f"estimator bandwidth: found {bandwidth_hz!r} Hz, expected > 0 "
                             f"and at most a fifth of the servo rate "
                             f"{1e9 / period_ns / 5:g} Hz")
        self.omega = 2 * math.pi * bandwidth_hz
        self.period_ns = int(period_ns)
        self.state = np.zeros((2, N_LEGS))       # rows: length_m, rate_mps (one block)
        self.length_m, self.rate_mps = self.state
        self._no_acc = np.zeros(N_LEGS)
        self._t_ns: int | None = None
        self._dt_ns = -1
        self.alpha = self.beta = 0.0

    def reset(self, length_m: np.ndarray, t_ns: int) -> None:
        """Start at rest at ``length_m`` (6,) m, time ``t_ns``."""
        self.length_m[:] = length_m
        self.rate_mps[:] = 0.0
        self._t_ns = int(t_ns)

    def _gains(self, dt_ns: int) -> None:
        if dt_ns != self._dt_ns:        # a scalar exp only when the step changes
            self._dt_ns = dt_ns
            self.alpha, self.beta = observer_gains(self.omega, dt_ns * 1e-9)

    def advance(self, t_ns: int) -> float:
        """Move the observer's time to ``t_ns``; returns the step dt, s, with ``alpha`` and
        ``beta`` set for it, or 0.0 for the first measurement (the caller resets: length
        to the measurement, rate 0). ``update`` uses it; so does the servo's fused tick."""
        if self._t_ns is None:
            self._t_ns = int(t_ns)
            return 0.0
        # A time that stands still or runs back (lock-step callers) counts as one period;
        # a gap is bounded so that one late read cannot blow the prediction up.
        dt_ns = t_ns - self._t_ns
        if dt_ns <= 0:
            dt_ns = self.period_ns
        dt_ns = min(dt_ns, 50 * self.period_ns)
        self._t_ns = t_ns
        self._gains(dt_ns)
        return dt_ns * 1e-9

    def update(self, length_m: np.ndarray, t_ns: int, acc_mps2: np.ndarray | None) -> np.ndarray:
        """One measurement ``length_m`` (6,) at ``t_ns``; ``acc_mps2`` (6,) the acceleration
        fed forward (None: 0). Returns ``rate_mps`` (the estimate, a view kept by this)."""
        dt = self.advance(t_ns)
        if dt == 0.0:
            self.reset(length_m, t_ns)
            return self.rate_mps
        has_acc = acc_mps2 is not None
        observer_update(self.length_m, self.rate_mps, length_m,
                        acc_mps2 if has_acc else self._no_acc, has_acc, dt, self.alpha,
                        self.beta)
        return self.rate_mps


class Differencer:
    """Plain differencing, (l_k - l_k-1) / dt: the reference the observer is measured
    against (same interface: ``update(length_m, t_ns, acc_mps2) -> rate_mps``)."""

    def __init__(self, period_ns: int):
        self.period_ns = int(period_ns)
        self.length_m = np.zeros(N_LEGS)
        self.rate_mps = np.zeros(N_LEGS)
        self._t_ns: int | None = None

    def reset(self, length_m: np.ndarray, t_ns: int) -> None:
        self.length_m[:] = length_m
        self.rate_mps[:] = 0.0
        self._t_ns = int(t_ns)

    def update(self, length_m: np.ndarray, t_ns: int, acc_mps2=None) -> np.ndarray:
        if self._t_ns is None:
            self.reset(length_m, t_ns)
            return self.rate_mps
        dt_ns = t_ns - self._t_ns
        if dt_ns <= 0:
            dt_ns = self.period_ns
        self._t_ns = t_ns
        np.subtract(length_m, self.length_m, out=self.rate_mps)
        self.rate_mps *= 1e9 / dt_ns
        self.length_m[:] = length_m
        return self.rate_mps
