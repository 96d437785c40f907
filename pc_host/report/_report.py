"""report.json: the figures of one run (docs/run-folder.md lists every key).

The headline figures (the issue's names at the top level) are over the tracking phase:
the ticks that tracked the setpoints of run.json's ``track`` phase (``setpoint.tick`` in
its range), without the settling after any step of the setpoint (a jump of l_d faster
than the actuator's rated speed: eq. (10) as printed steps at 0.2 s and 12 s), which is
reported apart (``phases.step``) like the approach, the settle and the finish.
"""

from __future__ import annotations

import numpy as np

from pc_host.report._metrics import (
    TRANSIENT_S,
    inside_fraction_after_transient,
    perturbation,
    selection_figures,
)
from pc_host.report._offline import Offline, recompute
from pc_host.report._timing import timing_block
from pc_host.runlog import Run, json_safe
from pc_host.trajectory import PaperSmoothTrajectory, PaperTrajectory
from pc_host.trajectory._paper import WINDOW_START_S
from shared.clock import seconds_to_ticks
from shared.names import POSE_AXES, POSE_UNITS

REPORT_VERSION = 1
# s after a step of the setpoint reported as the step's response, not as tracking.
STEP_SETTLE_S = 0.5
# The target window for the paper's experiment: trajectory time 1..12 s.
PAPER_WINDOW_S = (1.0, 12.0)
_PAPER = (PaperTrajectory.name, PaperSmoothTrajectory.name)


def tracking_mask(run: Run) -> tuple[np.ndarray, str]:
    """The rows that tracked the track phase's setpoints (all with a setpoint if run.json
    names no phases), and where that came from."""
    sp_tick = run.telemetry["setpoint"]["tick"]
    span = (run.meta.get("phases") or {}).get("track")
    if span:
        return (sp_tick >= span[0]) & (sp_tick <= span[1]), "phase 'track' of run.json"
    return sp_tick >= 0, "every tick with a setpoint (run.json has no 'track' phase)"


def motion_ticks(run: Run) -> int:
    """The rows logged in any phase of run.json (with a setpoint, if it names none): 0 for a
    run stopped before any motion, which has nothing to report."""
    sp_tick = run.telemetry["setpoint"]["tick"]
    spans = list((run.meta.get("phases") or {}).values())
    return int(_in(sp_tick, spans).sum()) if spans else int((sp_tick >= 0).sum())


def _steps(run: Run, track: np.ndarray) -> list[list[int]]:
    """[first, last] setpoint ticks of each step's settling window within ``track``."""
    sp = run.telemetry["setpoint"]
    ticks, l_d = sp["tick"], sp["l_d_m"]
    period_ns = run.config.dsp.period_ns
    limit = run.config.actuator.speed_max_mps * period_ns * 1e-9
    pair = track[1:] & track[:-1] & (np.diff(ticks) == 1)
    jump = pair & (np.abs(np.diff(l_d, axis=0)).max(axis=1) > limit)
    settle = seconds_to_ticks(STEP_SETTLE_S, period_ns)
    return [[int(t), int(t) + settle] for t in ticks[1:][jump]]


def _in(ticks: np.ndarray, spans) -> np.ndarray:
    out = np.zeros(len(ticks), bool)
    for a, b in spans:
        out |= (ticks >= a) & (ticks <= b)
    return out


def trajectory_time_offset(meta: dict) -> float | None:
    """The trajectory's time at the first tick of the track phase (s), where known: 0 for
    ``--step`` and paper-smooth, 0.2 s for paper; None for others (files, ptp)."""
    name = meta.get("trajectory")
    if name not in _PAPER:
        return None
    return 0.0 if meta.get("step") or name == PaperSmoothTrajectory.name else WINDOW_START_S


def _selections(run: Run, track: np.ndarray) -> tuple[np.ndarray, dict, list]:
    """(the headline mask, {name: mask} of every phase reported apart, the steps)."""
    sp_tick = run.telemetry["setpoint"]["tick"]
    steps = _steps(run, track)
    stepping = track & _in(sp_tick, steps)
    out = {name: _in(sp_tick, [span]) for name, span in (run.meta.get("phases") or {}).items()}
    if steps:
        out["step"] = stepping
    offset = trajectory_time_offset(run.meta)
    if offset is not None and track.any():
        first = int(sp_tick[track][0])
        period_ns = run.config.dsp.period_ns
        a, b = (first + seconds_to_ticks(t - offset, period_ns) for t in PAPER_WINDOW_S)
        out["track_1_12s"] = track & ~stepping & (sp_tick >= a) & (sp_tick <= b)
    return track & ~stepping, out, steps


def _definitions(run: Run) -> dict:
    s_o = run.config.control.s_o_mps
    return {
        "pose_error": "pose minus commanded pose (FK of setpoint l_d), per axis "
                      "[x, y, z, alpha, beta, gamma] in m and rad; 'true': the plant's true "
                      "pose (ticks with truth_valid), 'encoder': FK of the measured l_m",
        "leg_error": "feedback e_m = l_m - l_d per leg, m (leg_error_true: true_l - l_d)",
        "sliding_inside_boundary_fraction": f"share of ticks with |s_j| <= s_o = {s_o:g} m/s "
                                            "(the width of the law's sat(s, s_o))",
        "after_transient": f"per leg from the later of the tracking's first tick + "
                           f"{TRANSIENT_S:g} s and the leg's first tick inside the layer",
        "chattering_n": "RMS of the force's second difference u[k+1] - 2u[k] + u[k-1] over "
                        "consecutive ticks, N; chattering_feedforward_n: the same of "
                        "M l_dd_d + V + G of the model used (the smooth reference)",
        "delay_perturbation": "model used at tick t (computed from the feedback of "
                              "model_tick) against the model at tick t's own feedback: "
                              "M: row norm ||dM_j|| / ||M_j||; G: |dG_j| / max_k |G_k|; "
                              "V: |dV_j| / RMS of the leg's total nominal force "
                              "M l_dd_d + V + G over the tracking (V passes near zero); %",
        "tracking": f"the track phase without {STEP_SETTLE_S:g} s after each step of the "
                    "setpoint (a jump of l_d above the actuator's rated speed)",
    }


def compute_report(run: Run, offline: Offline | None = None) -> dict:
    """The contents of report.json for ``run`` (JSON-safe: floats, lists, None where there
    is nothing to measure). ``offline``: ``recompute(run.config, run.telemetry)`` if done."""
    tel, config = run.telemetry, run.config
    off = offline if offline is not None else recompute(config, tel)
    track, source = tracking_mask(run)
    headline, phases, steps = _selections(run, track)
    figures = selection_figures(config, tel, off, headline)
    fb = tel["feedback"]
    after, ends = inside_fraction_after_transient(fb["s_mps"][headline],
                                                  fb["t_ns"][headline] * 1e-9,
                                                  config.control.s_o_mps)
    delay, _ = perturbation(tel, off, headline)
    meta = run.meta
    return json_safe({
        "report_version": REPORT_VERSION,
        "run": {"trajectory": meta.get("trajectory"), "mode": meta.get("mode"),
                "plant": meta.get("plant"), "outcome": meta.get("outcome"),
                "exit_code": meta.get("exit_code"), "complete": run.complete,
                "ticks": int(len(tel)), "period_ns": config.dsp.period_ns,
                "s_o_mps": config.control.s_o_mps,
                "force_peak_limit_n": config.actuator.force_peak_n},
        "tracking": {"source": source, "steps_excluded": steps},
        **figures,
        "sliding_inside_boundary_fraction_after_transient": after,
        "sliding_transient_end_s": ends,
        "delay_perturbation": delay,
        "phases": {name: selection_figures(config, tel, off, mask)
                   for name, mask in phases.items() if mask.any()},
        "timing": timing_block(tel, run.dynamics, meta),
        "units": {"pose": dict(zip(POSE_AXES, POSE_UNITS)), "leg": "m", "force": "N",
                  "sliding": "m/s", "percent": "%", "time": "ns unless named"},
        "definitions": _definitions(run),
    }, "report")
