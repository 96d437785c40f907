"""The table ``spm run`` and ``spm sim`` print at the end, from report.json's figures."""

from __future__ import annotations

import math

from rich.console import Group
from rich.table import Table
from rich.text import Text

from shared.names import POSE_AXES, POSE_ERROR_DISPLAY, leg_names


def _num(value, scale: float = 1.0, digits: int = 1) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    return f"{value * scale:.{digits}f}"


def _q(block: dict | None, key: str, scale: float, digits: int = 1) -> str:
    return "-" if not block or block.get(key) is None else _num(block[key], scale, digits)


def render_summary(report: dict, result) -> Group:
    """Rich renderables: the pose errors per axis, the legs, the timing, the outcome."""
    run = report.get("run", {})
    ok = result.exit_code == 0
    title = (f"{run.get('trajectory', '?')} - {run.get('mode', '?')}, "
             f"{run.get('plant', '?')} plant - "
             + ("completed" if ok else f"NOT completed: {result.outcome}"))
    rms, mx = report.get("pose_error_rms") or {}, report.get("pose_error_max") or {}
    pose = Table(title="pose error over the tracking (pose - commanded pose)",
                 title_justify="left")
    for col in ("axis", "RMS true", "max true", "RMS encoders", "max encoders", "unit"):
        pose.add_column(col, justify="left" if col in ("axis", "unit") else "right")
    for i, axis in enumerate(POSE_AXES):
        scale, unit = POSE_ERROR_DISPLAY[i]
        cells = [_num((d.get(src) or [None] * 6)[i], scale, 2)
                 for src in ("true", "encoder") for d in (rms, mx)]
        pose.add_row(axis, cells[0], cells[1], cells[2], cells[3], unit)
    legs = Table(title="legs", title_justify="left")
    for col in ("leg", "|e| RMS um", "in layer %", "after start %", "peak N", "RMS N",
                "chatter N"):
        legs.add_column(col, justify="left" if col == "leg" else "right")
    per_leg = [report.get(k) or [None] * 6 for k in (
        "leg_error_rms_m", "sliding_inside_boundary_fraction",
        "sliding_inside_boundary_fraction_after_transient", "force_peak_n", "force_rms_n",
        "chattering_n")]
    for j, name in enumerate(leg_names("leg ")):
        e, inside, after, peak, frms, chat = (v[j] for v in per_leg)
        legs.add_row(name, _num(e, 1e6, 2), _num(inside, 100, 2), _num(after, 100, 2),
                     _num(peak, 1, 0), _num(frms, 1, 0), _num(chat, 1, 2))
    t = report.get("timing", {})
    if run.get("mode") == "lockstep":     # virtual time: no lateness, no compute to show
        wall = (t.get("meta") or {}).get("wall_s")
        speed = f"{t.get('ticks', 0) / wall:,.0f} ticks/s of wall time" if wall else ""
        timing = Text(f"lock-step (virtual time): {t.get('ticks', '-')} ticks, {speed}; model "
                      f"age p50 {_q(t.get('model_age_ticks'), 'p50', 1, 0)} ticks; PC model "
                      f"p50 {_q(t.get('pc_compute_ns'), 'p50', 1e-3)} us")
        return Group(Text(title, style="bold green" if ok else "bold red"), pose, legs, timing)
    timing = Text(
        f"timing: lateness p99 {_q(t.get('lateness_ns'), 'p99', 1e-3)} us, max "
        f"{_q(t.get('lateness_ns'), 'max', 1e-3)} us; DSP compute p50 "
        f"{_q(t.get('exec_ns'), 'p50', 1e-3)} us, p99 {_q(t.get('exec_ns'), 'p99', 1e-3)} us; "
        f"overruns {t.get('overruns', '-')}; model age p50 "
        f"{_q(t.get('model_age_ticks'), 'p50', 1, 0)}, p99 "
        f"{_q(t.get('model_age_ticks'), 'p99', 1, 0)} ticks; PC model p50 "
        f"{_q(t.get('pc_compute_ns'), 'p50', 1e-3)} us; {t.get('ticks', '-')} ticks, "
        f"{t.get('ticks_missing', '-')} missing from the log")
    parts = [Text(title, style="bold green" if ok else "bold red"), pose, legs, timing]
    dsp = (t.get("meta") or {}).get("dsp")
    if dsp and dsp.get("floor"):
        f = dsp["floor"]
        parts.append(Text(
            f"beside the floor: the DSP loop missed {dsp['overruns']} deadlines in "
            f"{dsp['ticks']} ticks; a bare loop {f['overruns']} in {f['ticks']} ticks just "
            f"before it ({f['gaps_over_1ms']} wake-ups >= 1 ms late, worst "
            f"{_q(f.get('lateness_ns'), 'max', 1e-6, 2)} ms)"))
    refused = ((dsp or {}).get("realtime") or {}).get("refused")
    if refused:
        parts.append(Text("the DSP ran without these real-time settings (not permitted "
                          "here): " + "; ".join(refused), style="yellow"))
    return Group(*parts)
