"""Peak and RMS actuator force per leg against the drive's ratings (for ``spm dynamics``)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from shared.config import Actuator


@dataclass(frozen=True)
class ForceSummary:
    """Per-leg force figures of a run, N, with the actuator's ratings.

    ``peak_n`` is max |u| and ``rms_n`` the root mean square of u over the samples (uniform
    in time); ``peak_exceeded`` says which legs need more than the drive's peak force and
    ``rated_exceeded`` which exceed its continuous (rated) force on RMS.
    """

    peak_n: np.ndarray
    rms_n: np.ndarray
    peak_time_s: np.ndarray
    force_peak_n: float
    force_rated_n: float

    @property
    def peak_exceeded(self) -> np.ndarray:
        return self.peak_n > self.force_peak_n

    @property
    def rated_exceeded(self) -> np.ndarray:
        return self.rms_n > self.force_rated_n

    def lines(self) -> list[str]:
        """A small table: one line per leg and a verdict."""
        out = [f"leg  peak |f| N (of {self.force_peak_n:g})   RMS f N (of {self.force_rated_n:g})"
               "   at t s"]
        for j in range(self.peak_n.size):
            flag = " PEAK EXCEEDED" if self.peak_exceeded[j] else (
                " above rated" if self.rated_exceeded[j] else "")
            peak_pct = 100 * self.peak_n[j] / self.force_peak_n
            rms_pct = 100 * self.rms_n[j] / self.force_rated_n
            out.append(f"{j + 1:>3}  {self.peak_n[j]:9.1f} {peak_pct:5.1f} %   "
                       f"{self.rms_n[j]:7.1f} {rms_pct:5.1f} %   {self.peak_time_s[j]:8.4f}{flag}")
        return out


class ForceAccumulator:
    """``ForceSummary`` figures gathered chunk by chunk, so that a long run need not be held.

    ``add(t_s, forces_n)`` takes (n,) times and (n, 6) forces, N, in time order. The peak of
    each leg is its first largest |u| (or its first NaN: a singular pose is never hidden by a
    later finite value); the RMS is over the samples passed with ``uniform=True`` (a uniform
    grid), others (extra instants such as a move's analytic peaks) count in the peaks only.
    The sum of squares is accumulated strictly in sample order (``np.cumsum``), so the
    figures are the same bit for bit however the samples are split into chunks.
    """

    def __init__(self) -> None:
        self.peak_n = np.full(6, -np.inf)
        self.peak_time_s = np.full(6, np.nan)
        self._sum_sq = np.zeros(6)
        self._count = 0

    def add(self, t_s: np.ndarray, forces_n: np.ndarray, uniform: bool = True) -> None:
        f = np.asarray(forces_n, dtype=float)
        if f.ndim != 2 or f.shape[1] != 6 or len(t_s) != f.shape[0]:
            raise ValueError(f"forces: found shape {f.shape} for {len(t_s)} times, "
                             "expected (N, 6)")
        if f.shape[0] == 0:
            return
        mag = np.abs(f)
        k = np.argmax(mag, axis=0)           # the first NaN, else the first largest
        value = mag[k, np.arange(6)]
        better = ~np.isnan(self.peak_n) & (np.isnan(value) | (value > self.peak_n))
        self.peak_n[better] = value[better]
        self.peak_time_s[better] = np.asarray(t_s, dtype=float)[k[better]]
        if uniform:
            sq = f * f
            sq[0] += self._sum_sq
            self._sum_sq = np.cumsum(sq, axis=0)[-1]
            self._count += f.shape[0]

    def summary(self, actuator: Actuator) -> ForceSummary:
        """The figures so far against ``actuator``'s ratings (RMS NaN before any uniform
        sample)."""
        with np.errstate(invalid="ignore", divide="ignore"):
            rms = np.sqrt(self._sum_sq / self._count) if self._count else np.full(6, np.nan)
        return ForceSummary(peak_n=self.peak_n.copy(), rms_n=rms,
                            peak_time_s=self.peak_time_s.copy(),
                            force_peak_n=float(actuator.force_peak_n),
                            force_rated_n=float(actuator.force_rated_n))


def summarise_forces(t_s: np.ndarray, forces_n: np.ndarray, actuator: Actuator) -> ForceSummary:
    """Peak and RMS of forces (N, 6) sampled at times t_s (N,) against ``actuator``'s ratings."""
    f = np.asarray(forces_n, dtype=float)
    if f.ndim != 2 or f.shape[1] != 6 or f.shape[0] == 0 or len(t_s) != f.shape[0]:
        raise ValueError(f"forces: found shape {f.shape} for {len(t_s)} times, expected (N, 6)")
    acc = ForceAccumulator()
    acc.add(t_s, f)
    return acc.summary(actuator)
