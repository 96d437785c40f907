"""The tracking figures of a selection of ticks: pose and leg errors, the sliding functions
against their boundary layer, forces, chattering, the delay perturbation of the model;
each gathered chunk by chunk (``add`` the chunks of a run in row order, then ``result``).

A selection is a boolean mask over the run's rows. Definitions (the report's "definitions"
block repeats them):

- pose error: pose - commanded pose (FK of l_d), per axis, m and rad; from the plant's true
  pose (rows where ``truth_valid``) and from FK of the encoders' l_m;
- leg error: ``feedback.e_m`` = l_m - l_d (encoders), and true_l - l_d (truth);
- inside the boundary layer: |s_j| <= s_o (``[control] s_o_mps``, the width of the law's
  sat(s, s_o): inside it the law is linear, dsp_node/_law.py);
- after the start transient: per leg, from the later of the selection's first tick +
  ``TRANSIENT_S`` and the leg's first tick inside the layer (the end of the reaching phase);
- chattering: the RMS of the force's second difference u[k+1] - 2 u[k] + u[k-1] over
  consecutive ticks, N (a smooth force of amplitude A at f Hz has a second difference of
  amplitude A (2 pi f T)^2, 0.017 A at 21 Hz and 1 ms; a force switching sign each tick
  gives 4 A), beside the same of the nominal feed-forward (the smooth part the law adds to);
- delay perturbation (Fig. 3): the model used at tick t (from the feedback of tick
  ``model_tick``) against the model at tick t's own feedback: M per leg as the row norm
  ||dM[j, :]|| / ||M[j, :]||, G per leg |dG_j| / max_k |G_k| (shared.dynamics.
  delay_perturbation), V per leg |dV_j| relative to the leg's RMS total nominal force
  (M l_dd_d + V + G over the selection): V itself passes near zero.

Sums are taken in row order whatever the chunks (the same figures bit for bit for any
split); maxima, counts and first/last ticks are exact. Percentiles of the delay
perturbation come from a histogram of 1024 bins an octave (a value reads back within
0.04 %; 0 and the maximum exactly): a run's rows are never held to sort them.
"""

from __future__ import annotations

import numpy as np

from pc_host.report._offline import Offline
from shared.config import Config
from shared.dynamics import ForceAccumulator, delay_perturbation

# s: the start transient lasts at least this long (six time constants 1/lambda of the sliding
# surface at the paper's 60 rad/s: an error left at the start has decayed by e^-6).
TRANSIENT_S = 0.1
PERCENTILES = (50.0, 90.0, 99.0)


class SumSq:
    """RMS per column of (n, k) rows added in chunks: the squares summed in row order."""

    def __init__(self, k: int = 6):
        self.sum, self.count = np.zeros(k), 0

    def add(self, x: np.ndarray) -> None:
        if len(x):
            self.sum = np.sum(np.concatenate([self.sum[None], x * x]), axis=0)
            self.count += len(x)

    def rms(self) -> list | None:
        return np.sqrt(self.sum / self.count).tolist() if self.count else None


class MaxAbs:
    """max |x| per column of rows added in chunks (None before any); ``fn``, ``reduce``:
    another function of the rows and another extreme (the legs' min and max)."""

    def __init__(self):
        self.value = None

    def add(self, x: np.ndarray, fn=np.abs, reduce=np.max) -> None:
        if len(x):
            part = reduce(fn(x), axis=0)
            self.value = part if self.value is None else reduce([self.value, part], axis=0)

    def result(self) -> list | None:
        return None if self.value is None else self.value.tolist()


def _finite_rows(x: np.ndarray) -> np.ndarray:
    return x[np.all(np.isfinite(x), axis=1)] if x.ndim == 2 else x[np.isfinite(x)]


class Chattering:
    """RMS of x[k+1] - 2 x[k] + x[k-1] (x (n, 6)) over consecutive ticks all in the mask,
    the rows chunk by chunk (the last two of each carried into the next)."""

    def __init__(self):
        self._sq = SumSq()
        self._tail = None          # (x, ticks, mask) of the last two rows seen
        self._rows = 0

    def add(self, x: np.ndarray, ticks: np.ndarray, mask: np.ndarray) -> None:
        self._rows += len(x)
        if self._tail is not None:
            x, ticks, mask = (np.concatenate([t, c]) for t, c in zip(self._tail, (x, ticks,
                                                                                  mask)))
        if len(x) >= 3:
            ok = mask[2:] & mask[1:-1] & mask[:-2] & (ticks[2:] - ticks[:-2] == 2)
            d2 = (x[2:] - 2 * x[1:-1] + x[:-2])[ok]
            self._sq.add(_finite_rows(d2))
        self._tail = (x[-2:], ticks[-2:], mask[-2:])

    def result(self) -> list | None:
        return None if self._rows < 3 else self._sq.rms()


class Selection:
    """The tracking figures of the rows of one selection (module docstring): ``add(tel,
    off, mask)`` for each chunk (telemetry rows, their Offline, the selection's mask of
    them), ``result()`` lists of 6 per leg or axis, None where there is nothing to
    measure."""

    def __init__(self, config: Config):
        self.config = config
        self.ticks = self.truth_ticks = 0
        self.first = self.last = None
        self.err = {"true": (SumSq(), MaxAbs()), "encoder": (SumSq(), MaxAbs())}
        self.leg_rms, self.leg_max, self.leg_true = SumSq(), MaxAbs(), SumSq()
        self.l_min, self.l_max, self.s_max = MaxAbs(), MaxAbs(), MaxAbs()
        self.inside = np.zeros(6, np.int64)
        self.forces = ForceAccumulator()
        self.chatter, self.chatter_ff = Chattering(), Chattering()

    def add(self, tel: np.ndarray, off: Offline, mask: np.ndarray) -> None:
        fb, sp = tel["feedback"], tel["setpoint"]
        ticks = np.asarray(fb["tick"])
        self.chatter.add(fb["u_n"], ticks, mask)
        self.chatter_ff.add(off.feedforward_n, ticks, mask)
        if not mask.any():
            return
        truth = mask & (tel["truth_valid"] == 1)
        self.ticks += int(mask.sum())
        self.truth_ticks += int(truth.sum())
        self.first = int(ticks[mask][0]) if self.first is None else self.first
        self.last = int(ticks[mask][-1])
        for key, e in (("true", (tel["true_pose_m_rad"] - off.pose_cmd)[truth]),
                       ("encoder", (off.pose_enc - off.pose_cmd)[mask])):
            e = _finite_rows(e)
            self.err[key][0].add(e)
            self.err[key][1].add(e)
        e_m = fb["e_m"][mask]
        self.leg_rms.add(e_m)
        self.leg_max.add(e_m)
        self.leg_true.add((tel["true_l_m"] - sp["l_d_m"])[truth])
        l_m, s = fb["l_m"][mask], fb["s_mps"][mask]
        self.l_min.add(l_m, fn=np.asarray, reduce=np.min)
        self.l_max.add(l_m, fn=np.asarray, reduce=np.max)
        self.s_max.add(s)
        self.inside += np.sum(np.abs(s) <= self.config.control.s_o_mps, axis=0)
        self.forces.add(fb["t_ns"][mask] * 1e-9, fb["u_n"][mask])

    def result(self) -> dict:
        out = {
            "ticks": self.ticks,
            "tick_range": [self.first, self.last] if self.ticks else None,
            "truth_ticks": self.truth_ticks,
            "pose_error_rms": {k: v[0].rms() for k, v in self.err.items()},
            "pose_error_max": {k: v[1].result() for k, v in self.err.items()},
            "leg_error_rms_m": self.leg_rms.rms(),
            "leg_error_max_m": self.leg_max.result(),
            "leg_error_true_rms_m": self.leg_true.rms(),
            # The measured legs' extremes, for the summary to read against the stroke.
            "leg_length_min_m": self.l_min.result(),
            "leg_length_max_m": self.l_max.result(),
            "sliding_inside_boundary_fraction": (
                (self.inside / self.ticks).tolist() if self.ticks else None),
            "sliding_max_abs_mps": self.s_max.result(),
            "force_peak_n": None, "force_rms_n": None,
            "chattering_n": self.chatter.result(),
            "chattering_feedforward_n": self.chatter_ff.result(),
        }
        if self.ticks:
            forces = self.forces.summary(self.config.actuator)
            out["force_peak_n"], out["force_rms_n"] = forces.peak_n.tolist(), forces.rms_n.tolist()
        return out


class AfterTransient:
    """(fraction per leg, transient end per leg in s since the first row) of the sliding
    functions s (n, 6) at increasing times t_s (n,) inside |s| <= s_o after the start
    transient (module docstring), the rows of the selection chunk by chunk."""

    def __init__(self, s_o: float):
        self.s_o, self.t0, self.rows = s_o, None, 0
        self.end = [None] * 6
        self.after = np.zeros(6, np.int64)
        self.inside_after = np.zeros(6, np.int64)

    def add(self, s: np.ndarray, t_s: np.ndarray) -> None:
        if not len(s):
            return
        self.rows += len(s)
        self.t0 = t_s[0] if self.t0 is None else self.t0
        inside = np.abs(s) <= self.s_o
        for j in range(6):
            if self.end[j] is None:
                first = np.flatnonzero(inside[:, j])
                if not len(first):
                    continue
                self.end[j] = max(self.t0 + TRANSIENT_S, t_s[first[0]])
            after = t_s >= self.end[j]
            self.after[j] += int(after.sum())
            self.inside_after[j] += int(inside[after, j].sum())

    def result(self) -> tuple[list, list]:
        fractions, ends = [], []
        for j in range(6):
            if self.end[j] is None:
                fractions.append(0.0 if self.rows else None)
                ends.append(None)
                continue
            fractions.append(float(self.inside_after[j] / self.after[j])
                             if self.after[j] else None)
            ends.append(float(self.end[j] - self.t0))
        return fractions, ends


# The perturbation's histograms: 1024 bins an octave over 2^-40 .. 2^40 (a value above
# or below counts in the last or first bin), zeros apart.
_BINS_OCTAVE = 1024
_LOG2_RANGE = 40


class Percentiles:
    """p50, p90, p99 and max per column of non-negative rows (n, k) added in chunks, rows
    with a NaN or an infinity dropped (module docstring: within 0.04 %)."""

    def __init__(self, k: int = 6):
        self.k, self.count = k, 0
        self.zeros = np.zeros(k, np.int64)
        self.bins = np.zeros((k, 2 * _LOG2_RANGE * _BINS_OCTAVE), np.int64)
        self.max = np.full(k, -np.inf)

    def add(self, x: np.ndarray) -> None:
        x = _finite_rows(np.asarray(x, dtype=float).reshape(len(x), self.k))
        if not len(x):
            return
        self.count += len(x)
        self.max = np.maximum(self.max, x.max(axis=0))
        with np.errstate(divide="ignore"):
            b = np.floor((np.log2(x) + _LOG2_RANGE) * _BINS_OCTAVE)
        nbins = self.bins.shape[1]
        for j in range(self.k):
            zero = x[:, j] <= 0
            self.zeros[j] += int(zero.sum())
            idx = np.clip(b[~zero, j], 0, nbins - 1).astype(np.int64)
            self.bins[j] += np.bincount(idx, minlength=nbins)

    def _value(self, j: int, rank: int, cum: np.ndarray) -> float:
        if rank < self.zeros[j]:
            return 0.0
        if rank == self.count - 1:
            return float(self.max[j])
        b = int(np.searchsorted(cum, rank - self.zeros[j], side="right"))
        return min(2.0 ** ((b + 0.5) / _BINS_OCTAVE - _LOG2_RANGE), float(self.max[j]))

    def result(self) -> dict:
        if not self.count:
            return {"count": 0, "p50": None, "p90": None, "p99": None, "max": None}
        out = {"count": int(self.count)}
        cums = [np.cumsum(self.bins[j]) for j in range(self.k)]
        for q in PERCENTILES:
            pos = q / 100 * (self.count - 1)       # numpy's 'linear' between order statistics
            lo, frac = int(np.floor(pos)), pos - np.floor(pos)
            vals = []
            for j in range(self.k):
                a = self._value(j, lo, cums[j])
                b = self._value(j, min(lo + 1, self.count - 1), cums[j]) if frac else a
                vals.append(a + frac * (b - a))
            out[f"p{q:g}"] = vals if self.k > 1 else vals[0]
        out["max"] = self.max.tolist() if self.k > 1 else float(self.max[0])
        return out


class Counts:
    """Exact percentiles (numpy's 'linear') and counts of integer values added in chunks,
    held as {value: count} (model ages: a few distinct values)."""

    def __init__(self):
        self.values, self.counts = np.zeros(0, np.int64), np.zeros(0, np.int64)

    def add(self, x: np.ndarray) -> None:
        v, c = np.unique(np.asarray(x, dtype=np.int64), return_counts=True)
        self.values, inv = np.unique(np.concatenate([self.values, v]), return_inverse=True)
        counts = np.zeros(len(self.values), np.int64)
        np.add.at(counts, inv, np.concatenate([self.counts, c]))
        self.counts = counts

    def result(self) -> dict:
        n = int(self.counts.sum())
        if not n:
            return {"count": 0, "p50": None, "p90": None, "p99": None, "max": None}
        cum = np.cumsum(self.counts)
        out = {"count": n}
        for q in PERCENTILES:
            pos = q / 100 * (n - 1)
            lo = int(np.floor(pos))
            a, b = (float(self.values[np.searchsorted(cum, r, side="right")])
                    for r in (lo, min(lo + 1, n - 1)))
            out[f"p{q:g}"] = a + (pos - lo) * (b - a)
        out["max"] = float(self.values[-1])
        return out


class Perturbation:
    """Fig. 3's percentages over the selected rows whose model is known: ``add(tel, off,
    mask)`` per chunk, ``result()`` the percentiles of each. V's scale (the RMS total force
    over the selection) is known at the end only: |dV| is gathered, then scaled."""

    def __init__(self):
        self.m, self.dv, self.g = Percentiles(), Percentiles(), Percentiles()
        self.total = SumSq()
        self.age = Counts()

    def add(self, tel: np.ndarray, off: Offline, mask: np.ndarray) -> None:
        self.total.add(_finite_rows(off.total_now_n[mask]))
        m_pct, dv, g_pct, rows = perturbation_rows(off, mask)
        self.m.add(m_pct)
        self.dv.add(dv)
        self.g.add(g_pct)
        self.age.add(np.asarray(tel["status"]["model_age_ticks"])[rows])

    def scale(self) -> np.ndarray:
        rms = self.total.rms()
        return np.full(6, np.nan) if rms is None else np.asarray(rms)

    def result(self) -> dict:
        scale = self.scale()
        v = self.dv.result()
        with np.errstate(divide="ignore", invalid="ignore"):
            for key in ("p50", "p90", "p99", "max"):
                if v[key] is not None:
                    v[key] = (100.0 * np.asarray(v[key]) / scale).tolist()
        return {"m_row_pct": self.m.result(), "v_of_total_force_pct": v,
                "g_pct": self.g.result(), "model_age_ticks": self.age.result(),
                "total_force_rms_n": scale.tolist()}


def perturbation_rows(off: Offline, mask: np.ndarray):
    """(M %, |dV| N, G %, the rows) of the chunk's rows in ``mask`` whose model is known."""
    used = off.model_row >= 0
    rows = np.flatnonzero(mask & used)
    pick = np.flatnonzero(mask[used])            # among the used rows, in order
    if not len(rows):
        empty = np.zeros((0, 6))
        return empty, empty, empty, rows
    p = delay_perturbation((off.used_m_kg[pick], off.used_v_n[pick], off.used_g_n[pick]),
                           (off.m_kg[rows], off.v_n[rows], off.g_n[rows]))
    return p.m_leg_pct, np.abs(off.v_n[rows] - off.used_v_n[pick]), p.g_leg_pct, rows
