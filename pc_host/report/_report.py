"""report.json: the figures of one run (docs/run-folder.md lists every key), computed in
chunks of rows in bounded memory.

The headline figures (the issue's names at the top level) are over the tracking phase:
the ticks that tracked the setpoints of run.json's ``track`` phase (``setpoint.tick`` in
its range), without the settling after any step of the setpoint (a jump of l_d faster
than the actuator's rated speed: eq. (10) as printed steps at 0.2 s and 12 s), which is
reported apart (``phases.step``) like the approach, the settle and the finish.

Two passes over the log, a chunk of rows at a time (``pc_host.runlog.row_chunks``): the
first reads the ticks (the one whole column kept: 8 B a tick, to find each model's row),
the steps, the tracking's first tick and counts; the second recomputes the offline arrays
of each chunk (``OfflineStream``) and adds it to every figure's accumulator
(``_metrics``, ``_timing``) and to the figures' envelopes (``_series``). Nothing else
grows with the run; any chunk size gives the same figures (tests/pc_host/report/
test_chunks.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pc_host.report._metrics import (
    TRANSIENT_S,
    AfterTransient,
    Perturbation,
    Selection,
)
from pc_host.report._offline import OfflineStream, model_rows
from pc_host.report._series import FigureSeries, SeriesSpec
from pc_host.report._timing import Timing
from pc_host.runlog import REPORT_CHUNK_ROWS, Run, json_safe, row_chunks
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


def motion_ticks(run: Run, chunk_rows: int = REPORT_CHUNK_ROWS) -> int:
    """The rows logged in any phase of run.json (with a setpoint, if it names none): 0 for a
    run stopped before any motion, which has nothing to report."""
    spans = list((run.meta.get("phases") or {}).values())
    count = 0
    for _, rows in row_chunks(run.telemetry, chunk_rows):
        sp_tick = rows["setpoint"]["tick"]
        count += int(_in(sp_tick, spans).sum()) if spans else int((sp_tick >= 0).sum())
    return count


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


@dataclass
class Plan:
    """What the first pass found: the run's feedback ticks (n,), the steps' settling
    windows [first, last] setpoint ticks, the tracking's first setpoint tick and its row
    counts, the largest row - model row (the offline stream's lookback)."""

    ticks: np.ndarray
    track_span: list | None
    steps: list
    first_track: int | None
    tracked: int
    tracked_modelled: int
    lookback: int
    window: tuple | None = None        # [a, b] setpoint ticks of the paper's 1-12 s

    def track(self, sp_tick: np.ndarray) -> np.ndarray:
        """The rows that tracked the track phase's setpoints (all with a setpoint if
        run.json names no phases)."""
        if self.track_span:
            return (sp_tick >= self.track_span[0]) & (sp_tick <= self.track_span[1])
        return sp_tick >= 0

    def masks(self, sp_tick: np.ndarray, phases: dict) -> tuple:
        """(the tracking, the headline mask, {name: mask} of every phase reported apart)."""
        track = self.track(sp_tick)
        stepping = track & _in(sp_tick, self.steps)
        out = {name: _in(sp_tick, [span]) for name, span in phases.items()}
        if self.steps:
            out["step"] = stepping
        if self.window is not None:
            a, b = self.window
            out["track_1_12s"] = track & ~stepping & (sp_tick >= a) & (sp_tick <= b)
        return track, track & ~stepping, out


def _plan(run: Run, chunk_rows: int) -> Plan:
    """The first pass (module docstring)."""
    n = len(run.telemetry)
    ticks = np.empty(n, np.int64)
    period_ns = run.config.dsp.period_ns
    limit = run.config.actuator.speed_max_mps * period_ns * 1e-9
    plan = Plan(ticks=ticks, track_span=(run.meta.get("phases") or {}).get("track"),
                steps=[], first_track=None, tracked=0, tracked_modelled=0, lookback=0)
    prev = None                      # the last row's (track, setpoint tick, l_d)
    for a, rows in row_chunks(run.telemetry, chunk_rows):
        b = a + len(rows)
        ticks[a:b] = rows["feedback"]["tick"]
        sp = rows["setpoint"]
        sp_tick, l_d = np.asarray(sp["tick"], np.int64), np.asarray(sp["l_d_m"])
        track = plan.track(sp_tick)
        k = model_rows(ticks[:b], np.asarray(rows["status"]["model_tick"]))
        used = k >= 0
        if used.any():
            plan.lookback = max(plan.lookback, int((np.flatnonzero(used) + a - k[used]).max()))
        plan.tracked += int(track.sum())
        plan.tracked_modelled += int((track & used).sum())
        if plan.first_track is None and track.any():
            plan.first_track = int(sp_tick[track][0])
        if prev is not None:
            track, sp_tick = np.concatenate([[prev[0]], track]), np.concatenate([[prev[1]],
                                                                                 sp_tick])
            l_d = np.concatenate([prev[2][None], l_d])
        pair = track[1:] & track[:-1] & (np.diff(sp_tick) == 1)
        jump = pair & (np.abs(np.diff(l_d, axis=0)).max(axis=1) > limit)
        settle = seconds_to_ticks(STEP_SETTLE_S, period_ns)
        plan.steps += [[int(t), int(t) + settle] for t in sp_tick[1:][jump]]
        prev = (track[-1], sp_tick[-1], l_d[-1].copy())
    offset = trajectory_time_offset(run.meta)
    if offset is not None and plan.tracked:
        plan.window = tuple(plan.first_track + seconds_to_ticks(t - offset, period_ns)
                            for t in PAPER_WINDOW_S)
    return plan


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


def report_pass(run: Run, figures: bool = True, chunk_rows: int = REPORT_CHUNK_ROWS):
    """(report.json's contents, the figures' series or None, the Timing) of ``run`` in two
    passes of ``chunk_rows`` rows (module docstring)."""
    config, meta = run.config, run.meta
    plan = _plan(run, chunk_rows)
    source = ("phase 'track' of run.json" if plan.track_span else
              "every tick with a setpoint (run.json has no 'track' phase)")
    phases = meta.get("phases") or {}
    stream = OfflineStream(config, plan.ticks, plan.lookback)
    head = Selection(config)
    apart: dict[str, Selection] = {}
    after = AfterTransient(config.control.s_o_mps)
    delay, timing = Perturbation(), Timing()
    series = FigureSeries(SeriesSpec(
        tracked=plan.tracked, tracked_modelled=plan.tracked_modelled,
        first_tick=plan.first_track or 0, period_ns=config.dsp.period_ns,
        offset_s=trajectory_time_offset(meta))) if figures else None
    for a, rows in row_chunks(run.telemetry, chunk_rows):
        off = stream.chunk(a, rows)
        track, headline, masks = plan.masks(rows["setpoint"]["tick"], phases)
        head.add(rows, off, headline)
        for name, mask in masks.items():
            apart.setdefault(name, Selection(config)).add(rows, off, mask)
        fb = rows["feedback"]
        after.add(fb["s_mps"][headline], fb["t_ns"][headline] * 1e-9)
        delay.add(rows, off, headline)
        timing.add(rows)
        if series is not None:
            series.add(rows, off, track)
    for _, rows in row_chunks(run.dynamics, chunk_rows):
        timing.add_models(rows)
    fractions, ends = after.result()
    report = json_safe({
        "report_version": REPORT_VERSION,
        "run": {"trajectory": meta.get("trajectory"), "mode": meta.get("mode"),
                "plant": meta.get("plant"), "outcome": meta.get("outcome"),
                "exit_code": meta.get("exit_code"), "complete": run.complete,
                "ticks": int(len(run.telemetry)), "period_ns": config.dsp.period_ns,
                "s_o_mps": config.control.s_o_mps,
                "force_peak_limit_n": config.actuator.force_peak_n},
        "tracking": {"source": source, "steps_excluded": plan.steps},
        **head.result(),
        "sliding_inside_boundary_fraction_after_transient": fractions,
        "sliding_transient_end_s": ends,
        "delay_perturbation": delay.result(),
        "phases": {name: sel.result() for name, sel in apart.items() if sel.ticks},
        "timing": timing.result(meta),
        "units": {"pose": dict(zip(POSE_AXES, POSE_UNITS)), "leg": "m", "force": "N",
                  "sliding": "m/s", "percent": "%", "time": "ns unless named"},
        "definitions": _definitions(run),
    }, "report")
    return report, series, timing


def compute_report(run: Run, chunk_rows: int = REPORT_CHUNK_ROWS) -> dict:
    """The contents of report.json for ``run`` (JSON-safe: floats, lists, None where there
    is nothing to measure), in chunks of ``chunk_rows`` rows."""
    return report_pass(run, figures=False, chunk_rows=chunk_rows)[0]
