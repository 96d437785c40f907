"""The tracking figures of a selection of ticks: pose and leg errors, the sliding functions
against their boundary layer, forces, chattering, the delay perturbation of the model.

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
"""

from __future__ import annotations

import numpy as np

from pc_host.report._offline import Offline
from shared.config import Config
from shared.dynamics import delay_perturbation, summarise_forces

# s: the start transient lasts at least this long (six time constants 1/lambda of the sliding
# surface at the paper's 60 rad/s: an error left at the start has decayed by e^-6).
TRANSIENT_S = 0.1
PERCENTILES = (50.0, 90.0, 99.0)
_PERTURBATION_ROWS = 8192     # rows of Fig. 3's percentages computed at a time


def _rms(x: np.ndarray) -> list | None:
    return np.sqrt(np.mean(x * x, axis=0)).tolist() if len(x) else None


def _max_abs(x: np.ndarray) -> list | None:
    return np.max(np.abs(x), axis=0).tolist() if len(x) else None


def _both(fn, true: np.ndarray, enc: np.ndarray) -> dict:
    return {"true": fn(true), "encoder": fn(enc)}


def _second_difference_rms(x: np.ndarray, ticks: np.ndarray, mask: np.ndarray) -> list | None:
    """RMS of x[k+1] - 2 x[k] + x[k-1] (x (n, 6)) over consecutive ticks all in ``mask``."""
    if len(x) < 3:
        return None
    ok = mask[2:] & mask[1:-1] & mask[:-2] & (ticks[2:] - ticks[:-2] == 2)
    d2 = (x[2:] - 2 * x[1:-1] + x[:-2])[ok]
    return _rms(d2[np.all(np.isfinite(d2), axis=1)])


def percentiles(x: np.ndarray) -> dict:
    """p50, p90, p99 and max per column of x (n, 6), NaN rows dropped (None when empty)."""
    x = x[np.all(np.isfinite(x), axis=1)] if x.ndim == 2 else x[np.isfinite(x)]
    if not len(x):
        return {"count": 0, "p50": None, "p90": None, "p99": None, "max": None}
    out = {"count": int(len(x))}
    for q, v in zip(PERCENTILES, np.percentile(x, PERCENTILES, axis=0)):
        out[f"p{q:g}"] = v.tolist()
    out["max"] = np.max(x, axis=0).tolist()
    return out


def inside_fraction_after_transient(s: np.ndarray, t_s: np.ndarray, s_o: float) -> tuple:
    """(fraction per leg, transient end per leg in s since the first row) of rows s (n, 6)
    at times t_s (n,) after the start transient (module docstring)."""
    inside = np.abs(s) <= s_o
    fractions, ends = [], []
    for j in range(s.shape[1]):
        first = np.flatnonzero(inside[:, j])
        if not len(first):
            fractions.append(0.0 if len(s) else None)
            ends.append(None)
            continue
        end = max(t_s[0] + TRANSIENT_S, t_s[first[0]])
        after = t_s >= end
        fractions.append(float(np.mean(inside[after, j])) if after.any() else None)
        ends.append(float(end - t_s[0]))
    return fractions, ends


def selection_figures(config: Config, telemetry: np.ndarray, off: Offline,
                      mask: np.ndarray) -> dict:
    """The tracking figures of the rows in ``mask`` (module docstring); lists of 6 per leg or
    axis, None where there is nothing to measure."""
    fb, sp = telemetry["feedback"], telemetry["setpoint"]
    ticks = np.asarray(fb["tick"])
    truth = mask & (telemetry["truth_valid"] == 1)
    err_true = (telemetry["true_pose_m_rad"] - off.pose_cmd)[truth]
    err_enc = (off.pose_enc - off.pose_cmd)[mask]
    err_true, err_enc = (e[np.all(np.isfinite(e), axis=1)] for e in (err_true, err_enc))
    s = fb["s_mps"][mask]
    u = fb["u_n"][mask]
    out = {
        "ticks": int(mask.sum()),
        "tick_range": [int(ticks[mask][0]), int(ticks[mask][-1])] if mask.any() else None,
        "truth_ticks": int(truth.sum()),
        "pose_error_rms": _both(_rms, err_true, err_enc),
        "pose_error_max": _both(_max_abs, err_true, err_enc),
        "leg_error_rms_m": _rms(fb["e_m"][mask]),
        "leg_error_max_m": _max_abs(fb["e_m"][mask]),
        "leg_error_true_rms_m": _rms((telemetry["true_l_m"] - sp["l_d_m"])[truth]),
        # The measured legs' extremes, for the summary to read against the stroke.
        "leg_length_min_m": np.min(fb["l_m"][mask], axis=0).tolist() if mask.any() else None,
        "leg_length_max_m": np.max(fb["l_m"][mask], axis=0).tolist() if mask.any() else None,
        "sliding_inside_boundary_fraction": (
            np.mean(np.abs(s) <= config.control.s_o_mps, axis=0).tolist() if len(s) else None),
        "sliding_max_abs_mps": _max_abs(s),
        "force_peak_n": None, "force_rms_n": None,
        "chattering_n": _second_difference_rms(fb["u_n"], ticks, mask),
        "chattering_feedforward_n": _second_difference_rms(off.feedforward_n, ticks, mask),
    }
    if len(u):
        forces = summarise_forces(fb["t_ns"][mask] * 1e-9, u, config.actuator)
        out["force_peak_n"], out["force_rms_n"] = forces.peak_n.tolist(), forces.rms_n.tolist()
    return out


def perturbation(telemetry: np.ndarray, off: Offline, mask: np.ndarray) -> tuple[dict, dict]:
    """Fig. 3's percentages over the rows of ``mask`` whose model is known: (percentiles of
    each, the per-row series {"row", "m", "v", "g"} for the figure)."""
    rows = np.flatnonzero(mask & (off.model_row >= 0))
    total = off.total_now_n[mask]
    total = total[np.all(np.isfinite(total), axis=1)]
    scale = np.sqrt(np.mean(total * total, axis=0)) if len(total) else np.full(6, np.nan)
    m_pct, v_pct, g_pct = (np.empty((len(rows), 6)) for _ in range(3))
    # In chunks of rows: the models gathered by row (M alone 288 B a row, twice) and
    # delay_perturbation's differences were whole-run temporaries, 1.5 kB a row at the
    # report's peak (91 MiB of a 60 s run).
    for a in range(0, len(rows), _PERTURBATION_ROWS):
        r = rows[a:a + _PERTURBATION_ROWS]
        k = off.model_row[r]
        p = delay_perturbation((off.m_kg[k], off.v_n[k], off.g_n[k]),
                               (off.m_kg[r], off.v_n[r], off.g_n[r]))
        m_pct[a:a + len(r)], g_pct[a:a + len(r)] = p.m_leg_pct, p.g_leg_pct
        with np.errstate(divide="ignore", invalid="ignore"):
            v_pct[a:a + len(r)] = 100.0 * np.abs(off.v_n[r] - off.v_n[k]) / scale
    age = np.asarray(telemetry["status"]["model_age_ticks"])[rows].astype(float)
    series = {"row": rows, "m": m_pct, "v": v_pct, "g": g_pct}
    summary = {"m_row_pct": percentiles(m_pct), "v_of_total_force_pct": percentiles(v_pct),
               "g_pct": percentiles(g_pct), "model_age_ticks": percentiles(age),
               "total_force_rms_n": scale.tolist()}
    return summary, series
