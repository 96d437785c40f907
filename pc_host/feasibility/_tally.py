"""The worst of every quantity so far, chunk by chunk: a long trajectory is never held whole.

Every figure is the same whatever the chunks: the worst value is the first largest in time
order (or the first NaN, which nothing later hides), the notes come from consecutive grid
samples across chunk boundaries, and the forces' sums of squares are accumulated in sample
order (``shared.dynamics.ForceAccumulator``).
"""

from __future__ import annotations

import math

import numpy as np

from shared.config import Config
from shared.dynamics import ForceAccumulator
from shared.names import leg_label

from . import _report as r

# A jump between samples this much larger than the trajectory's own rate explains is a step
# in the commanded position (the paper's eq. 10 has two); reported, not a violation.
STEP_TOLERANCE_M = 1e-4
# A recording full of steps would bury the findings under its notes: the first few are
# listed, the rest counted.
MAX_STEP_NOTES = 10


class _Worst:
    """The first largest of a stream of (n, 6) per-leg or (n,) whole-machine scores."""

    def __init__(self) -> None:
        self.score = math.nan
        self.t_s = math.nan
        self.leg: int | None = None
        self._seen = False

    def add(self, scores: np.ndarray, t_s: np.ndarray) -> None:
        if scores.size == 0:
            return
        i = int(np.argmax(scores))        # np.argmax stops at the first NaN
        k, leg = divmod(i, 6) if scores.ndim == 2 else (i, None)
        score = float(scores.flat[i])
        if self._seen and (math.isnan(self.score) or not (math.isnan(score)
                                                          or score > self.score)):
            return
        self.score, self.t_s, self.leg, self._seen = score, float(t_s[k]), leg, True


class _Steps:
    """Notes on jumps of the legs that their rates do not explain (trapezoidal rule)."""

    def __init__(self) -> None:
        self.notes: list[str] = []
        self.unlisted = 0
        self._last: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    def add(self, t_s: np.ndarray, l: np.ndarray, ld: np.ndarray) -> None:
        if t_s.size == 0:
            return
        if self._last is not None:      # the pair that straddles the chunks' boundary
            t_s, l, ld = (np.concatenate([a, b]) for a, b in zip(self._last, (t_s, l, ld)))
        self._last = (t_s[-1:], l[-1:], ld[-1:])
        if t_s.size < 2:
            return
        dt = np.diff(t_s)[:, None]
        dl = np.diff(l, axis=0)
        jump = np.abs(dl - dt * (ld[1:] + ld[:-1]) / 2.0)
        steps = np.flatnonzero(jump.max(axis=1) > STEP_TOLERANCE_M)
        room = max(0, MAX_STEP_NOTES - len(self.notes))
        for k in steps[:room]:
            leg = int(np.argmax(jump[k]))
            self.notes.append(
                f"position step between t = {r.format_time(t_s[k])} and "
                f"{r.format_time(t_s[k + 1])} s: leg {leg_label(leg)} jumps "
                f"{dl[k, leg] * 1e3:+.3f} mm (the servo sees it as a step input)")
        self.unlisted += max(0, steps.size - room)

    def all_notes(self) -> list[str]:
        more = [f"... and {self.unlisted} more position step(s)"] if self.unlisted else []
        return self.notes + more


class Tally:
    """The running worst of each quantity of ``_report.QUANTITIES`` against ``config``."""

    def __init__(self, config: Config) -> None:
        self._config = config
        self._worst = {q: _Worst() for q in r.QUANTITIES[:5]}
        self._forces = ForceAccumulator()
        self._steps = _Steps()

    def add(self, t_s: np.ndarray, l: np.ndarray, ld: np.ndarray, ldd: np.ndarray,
            condition: np.ndarray, forces_n: np.ndarray, uniform: bool = True) -> None:
        """Samples (n,) s of the legs (n, 6) m, m/s, m/s^2, the condition (n,) and the forces
        (n, 6) N, in time order. ``uniform``: samples of the grid, which also count in the
        RMS force and the position steps; otherwise extra instants, in the worst values only.
        """
        w = self._worst
        w[r.SHORTEST_LEG].add(-l, t_s)
        w[r.LONGEST_LEG].add(l, t_s)
        w[r.LEG_SPEED].add(np.abs(ld), t_s)
        w[r.LEG_ACCELERATION].add(np.abs(ldd), t_s)
        w[r.CONDITION].add(condition, t_s)
        self._forces.add(t_s, forces_n, uniform)
        if uniform:
            self._steps.add(t_s, l, ld)

    def findings(self) -> list[r.Finding]:
        g, act = self._config.geometry, self._config.actuator
        w = self._worst
        out = [
            _finding(r.SHORTEST_LEG, w[r.SHORTEST_LEG], g.leg_length_min_m, "m", sign=-1.0),
            _finding(r.LONGEST_LEG, w[r.LONGEST_LEG], g.leg_length_max_m, "m"),
            _finding(r.LEG_SPEED, w[r.LEG_SPEED], act.speed_max_mps, "m/s"),
            _finding(r.LEG_ACCELERATION, w[r.LEG_ACCELERATION], act.acceleration_max_mps2,
                     "m/s^2"),
            _finding(r.CONDITION, w[r.CONDITION], self._config.kinematics.fk_condition_limit,
                     ""),
        ]
        forces = self._forces.summary(act)
        leg = int(np.argmax(forces.peak_n))       # the first NaN leg, else the largest
        out.append(_verdict(r.PEAK_FORCE, float(forces.peak_n[leg]),
                            float(forces.peak_time_s[leg]), leg, forces.force_peak_n, "N"))
        leg = int(np.argmax(forces.rms_n))
        out.append(_verdict(r.RMS_FORCE, float(forces.rms_n[leg]), None, leg,
                            forces.force_rated_n, "N"))
        return out

    def notes(self) -> list[str]:
        return self._steps.all_notes()


def _finding(quantity: str, worst: _Worst, limit: float, unit: str,
             sign: float = 1.0) -> r.Finding:
    """The finding of a score (value times ``sign``, so that the worst is the largest)."""
    return r.Finding(quantity, sign * worst.score, worst.t_s,
                     None if worst.leg is None else leg_label(worst.leg), limit, unit,
                     not worst.score <= sign * limit)


def _verdict(quantity: str, value: float, t_s: float | None, leg: int, limit: float,
             unit: str) -> r.Finding:
    # NaN compares false with everything: "not <=" makes a non-finite value a violation.
    return r.Finding(quantity, value, t_s, leg_label(leg), limit, unit, not value <= limit)
