"""The table ``spm run`` and ``spm sim`` print at the end, from report.json's figures, each
beside what it is to be read against.

- The pose errors beside the nominal plant's (the controller's own model, no departures),
  where they were measured for that trajectory (docs/error-budget.md, docs/run-folder.md):
  what the departures of the default plant cost.
- Per leg: |e| beside the encoder's count (the measurement's floor), the share inside the
  boundary layer beside its width s_o, the peak force beside the drive's peak, the RMS
  force beside its rated (continuous) force, the measured length's range beside the stroke;
  what is over is flagged, and said in a line.
- The DSP's timing beside the machine's floor (a bare loop measured just before it).
- Faults apart from warnings (``shared.servo_states.split_names``): a latched MODEL_STALE is
  a warning (the servo went on), not a fault of a completed run.
- A run stopped before it tracked shows the phases it ran (the approach, ...), not a table
  of dashes.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from rich.console import Group
from rich.table import Table
from rich.text import Text

from shared.host_steal import describe_pauses
from shared.names import POSE_AXES, POSE_ERROR_DISPLAY, leg_names
from shared.servo_states import Fault

# The nominal plant's pose error RMS from the truth, [x, y, z] um and [alpha, beta, gamma]
# mdeg, measured in lock-step on the default machine over track_1_12s (spm sim --plant
# nominal): paper from docs/error-budget.md, paper-smooth from docs/run-folder.md.
NOMINAL_RMS = {
    "paper": (2.18, 2.19, 15.94, 0.079, 0.197, 0.277),
    "paper-smooth": (2.3, 2.5, 15.2, 0.08, 0.19, 0.29),
}
_WARNINGS = frozenset(f.name for f in Fault if f & Fault.warnings())


def _num(value, scale: float = 1.0, digits: int = 1) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    return f"{value * scale:.{digits}f}"


def _q(block: dict | None, key: str, scale: float, digits: int = 1) -> str:
    return "-" if not block or block.get(key) is None else _num(block[key], scale, digits)


def fault_line(faults: Sequence[str]) -> Text:
    """The DSP's latched bits by name: faults (red) apart from warnings (yellow)."""
    bad = [name for name in faults if name not in _WARNINGS]
    warn = [name for name in faults if name in _WARNINGS]
    line = Text("faults: ")
    line.append(", ".join(bad) if bad else "none", style="bold red" if bad else "green")
    if warn:
        line.append("; warnings (latched, the servo went on): ")
        line.append(", ".join(warn), style="yellow")
    return line


def _figures(report: dict) -> tuple[dict | None, str, str]:
    """The figures to show, over what, and a line that says why not the tracking's ("" for
    the tracking): a run stopped before it tracked shows those of the last phase that has
    ticks, one stopped before any motion none (None)."""
    if report.get("ticks"):                  # rows of the track phase (0: it never tracked)
        return report, "the tracking", ""
    phases = {k: v for k, v in (report.get("phases") or {}).items() if v and v.get("ticks")}
    if not phases:
        return None, "", "no figures: the run stopped before any motion"
    name = list(phases)[-1]
    return (phases[name], f"the {name}",
            f"the run stopped in the {name}, before it tracked: the figures are the {name}'s")


def _pose_table(figures: dict, over: str, nominal: Sequence[float] | None) -> Table:
    rms, mx = figures.get("pose_error_rms") or {}, figures.get("pose_error_max") or {}
    table = Table(title=f"pose error over {over} (pose - commanded pose)", title_justify="left")
    columns = ["axis", "RMS true", "max true", "RMS encoders", "max encoders"]
    if nominal:
        columns.append("nominal plant RMS")
    for col in (*columns, "unit"):
        table.add_column(col, justify="left" if col in ("axis", "unit") else "right")
    for i, axis in enumerate(POSE_AXES):
        scale, unit = POSE_ERROR_DISPLAY[i]
        cells = [_num((d.get(src) or [None] * 6)[i], scale, 2)
                 for src in ("true", "encoder") for d in (rms, mx)]
        ref = [f"{nominal[i]:g}"] if nominal else []
        table.add_row(axis, cells[0], cells[1], cells[2], cells[3], *ref, unit)
    return table


def _cell(value, limit, scale: float, digits: int) -> Text:
    """A figure, red with a '!' when above ``limit`` (None: no limit)."""
    text = _num(value, scale, digits)
    if limit is not None and value is not None and math.isfinite(value) and value > limit:
        return Text(text + " !", style="bold red")
    return Text(text)


def _legs_table(figures: dict, report: dict, limits: dict) -> tuple[Table, list[str]]:
    """The legs' figures with a first row of what each is read against, and the lines that
    say what is over."""
    table = Table(title="legs", title_justify="left")
    for col in ("leg", "|e| RMS um", "in layer %", "after start %", "peak N", "RMS N",
                "chatter N", "to stroke mm"):
        table.add_column(col, justify="left" if col == "leg" else "right")
    peak, rated, s_o, count, stroke = (limits.get(k) for k in (
        "peak_n", "rated_n", "s_o_mps", "count_m", "stroke_m"))
    table.add_row(Text("against", style="dim"),
                  Text("-" if count is None else f"count {count * 1e6:.2f}", style="dim"),
                  Text("-" if s_o is None else f"s_o {s_o:g}", style="dim"),
                  Text("100", style="dim"),
                  Text("-" if peak is None else f"peak {peak:g}", style="dim"),
                  Text("-" if rated is None else f"rated {rated:g}", style="dim"),
                  Text("-", style="dim"),
                  Text("-" if stroke is None else "> 0", style="dim"), end_section=True)
    # The share after the start transient is the tracking's alone (phases do not have it).
    after = report.get("sliding_inside_boundary_fraction_after_transient") \
        if figures is report else None
    per_leg = [figures.get(k) or [None] * 6 for k in (
        "leg_error_rms_m", "sliding_inside_boundary_fraction")]
    per_leg.append(after or [None] * 6)
    per_leg += [figures.get(k) or [None] * 6 for k in (
        "force_peak_n", "force_rms_n", "chattering_n")]
    lo, hi = (figures.get(k) or [None] * 6 for k in ("leg_length_min_m", "leg_length_max_m"))
    for j, name in enumerate(leg_names("leg ")):
        e, inside, after, fpeak, frms, chat = (v[j] for v in per_leg)
        table.add_row(name, _num(e, 1e6, 2), _num(inside, 100, 2), _num(after, 100, 2),
                      _cell(fpeak, peak, 1, 0), _cell(frms, rated, 1, 0), _num(chat, 1, 2),
                      _length_cell(lo[j], hi[j], stroke))
    lines = _over_lines(per_leg, peak, rated)
    outside = [f"leg {j + 1} {lo[j]:.4f}..{hi[j]:.4f} m" for j in range(6)
               if stroke and _outside(lo[j], hi[j], stroke)]
    if outside:
        lines.insert(0, f"over: a leg beyond the stroke {stroke[0]:g}..{stroke[1]:g} m: "
                        + ", ".join(outside))
    return table, lines


def _outside(lo, hi, stroke) -> bool:
    return lo is not None and hi is not None and (lo < stroke[0] or hi > stroke[1])


def _length_cell(lo, hi, stroke) -> Text:
    """How close the leg came to either end of the stroke, mm (negative: beyond it, red with
    a '!')."""
    if lo is None or hi is None or not stroke:
        return Text("-")
    text = f"{min(lo - stroke[0], stroke[1] - hi) * 1e3:.1f}"
    if _outside(lo, hi, stroke):
        return Text(text + " !", style="bold red")
    return Text(text)


def _over_lines(per_leg, peak, rated) -> list[str]:
    lines = []
    for values, limit, what in ((per_leg[3], peak, "peak force above the drive's peak"),
                                (per_leg[4], rated, "RMS force above the rated")):
        if limit is None:
            continue
        legs = [f"leg {j + 1} {v:.0f} N" for j, v in enumerate(values)
                if v is not None and math.isfinite(v) and v > limit]
        if legs:
            lines.append(f"over: {what} {limit:g} N on {', '.join(legs)}")
    known = [v for v in (*per_leg[3], *per_leg[4]) if v is not None]
    if known and not lines and peak is not None and rated is not None:
        lines.append(f"within: every leg's peak force at most the drive's {peak:g} N and its "
                     f"RMS at most the rated {rated:g} N")
    inside = [v for v in per_leg[2] if v is not None and math.isfinite(v)]
    if inside and min(inside) < 1.0:
        lines.append(f"note: after the start transient a leg left the boundary layer "
                     f"(least {100 * min(inside):.2f} % of ticks inside)")
    return lines


def _limits(report: dict, config) -> dict:
    """What the figures are read against: the config's if given, else the report's."""
    run = report.get("run", {})
    if config is None:
        return {"peak_n": run.get("force_peak_limit_n"), "s_o_mps": run.get("s_o_mps")}
    a = config.actuator
    g = config.geometry
    return {"peak_n": a.force_peak_n, "rated_n": a.force_rated_n,
            "s_o_mps": config.control.s_o_mps, "count_m": a.metres_per_count,
            "stroke_m": (g.leg_length_min_m, g.leg_length_max_m)}


def _timing(report: dict, run: dict) -> list:
    t = report.get("timing", {})
    if run.get("mode") == "lockstep":     # virtual time: no lateness, no compute to show
        wall = (t.get("meta") or {}).get("wall_s")
        speed = f"{t.get('ticks', 0) / wall:,.0f} ticks/s of wall time" if wall else ""
        return [Text(f"lock-step (virtual time): {t.get('ticks', '-')} ticks, {speed}; model "
                     f"age p50 {_q(t.get('model_age_ticks'), 'p50', 1, 0)} ticks; PC model "
                     f"p50 {_q(t.get('pc_compute_ns'), 'p50', 1e-3)} us")]
    dsp = (t.get("meta") or {}).get("dsp") or {}
    floor = dsp.get("floor") or {}
    beside = (f" (the floor's: p99 {_q(floor.get('lateness_ns'), 'p99', 1e-3)} us, max "
              f"{_q(floor.get('lateness_ns'), 'max', 1e-3)} us)" if floor else "")
    parts = [Text(
        f"timing: lateness p99 {_q(t.get('lateness_ns'), 'p99', 1e-3)} us, max "
        f"{_q(t.get('lateness_ns'), 'max', 1e-3)} us{beside}; DSP compute p50 "
        f"{_q(t.get('exec_ns'), 'p50', 1e-3)} us, p99 {_q(t.get('exec_ns'), 'p99', 1e-3)} us; "
        f"overruns {t.get('overruns', '-')}; model age p50 "
        f"{_q(t.get('model_age_ticks'), 'p50', 1, 0)}, p99 "
        f"{_q(t.get('model_age_ticks'), 'p99', 1, 0)} ticks; PC model p50 "
        f"{_q(t.get('pc_compute_ns'), 'p50', 1e-3)} us; {t.get('ticks', '-')} ticks, "
        f"{t.get('ticks_missing', '-')} missing from the log")]
    if floor:
        parts.append(Text(
            f"beside the floor: the DSP loop missed {dsp['overruns']} deadlines in "
            f"{dsp['ticks']} ticks; a bare loop {floor['overruns']} in {floor['ticks']} ticks "
            f"just before it ({floor['gaps_over_1ms']} wake-ups >= 1 ms late, worst "
            f"{_q(floor.get('lateness_ns'), 'max', 1e-6, 2)} ms)"))
    pauses = dsp.get("host_pauses") or {}
    if pauses.get("count"):
        parts.append(Text("host pauses: " + describe_pauses(
            pauses["count"], pauses["paused_ns"], pauses["longest_ns"])
            + " ([hal] pause_on_steal)", style="yellow"))
    refused = (dsp.get("realtime") or {}).get("refused")
    if refused:
        parts.append(Text("the DSP ran without these real-time settings (not permitted "
                          "here): " + "; ".join(refused), style="yellow"))
    return parts


def render_summary(report: dict, result, config=None, faults: Sequence[str] = (),
                   whole: bool = True) -> Group:
    """Rich renderables: the outcome with the faults apart from the warnings, the pose
    errors (beside the nominal plant's where known), the legs against their limits (from
    ``config``: the run's Config; None: those the report holds), the timing. ``faults``:
    the DSP's latched bits by name at the end; ``whole``: the run tracked the whole
    trajectory as by default (no --duration, no --step), so the nominal figures apply."""
    run = report.get("run", {})
    ok = result.exit_code == 0
    title = (f"{run.get('trajectory', '?')} - {run.get('mode', '?')}, "
             f"{run.get('plant', '?')} plant - "
             + ("completed" if ok else f"NOT completed: {result.outcome}"))
    figures, over, why = _figures(report)
    parts = [Text(title, style="bold green" if ok else "bold red"), fault_line(faults)]
    if why:
        parts.append(Text(why, style="yellow"))
    if figures is None:
        return Group(*parts, *_timing(report, run))
    # The nominal figures are of the whole trajectory as tracked by default: not beside a
    # part of it (--duration) or another reading of it (--step).
    nominal = NOMINAL_RMS.get(run.get("trajectory")) if figures is report and whole else None
    legs, lines = _legs_table(figures, report, _limits(report, config))
    parts += [_pose_table(figures, over, nominal), legs]
    styles = {"over": "red", "within": "green"}
    parts += [Text(line, style=styles.get(line.split(":")[0], "yellow")) for line in lines]
    if nominal:
        parts.append(Text("nominal plant: the controller's own model (spm sim --plant "
                          "nominal, the default machine, eq. 10's 1-12 s; "
                          "docs/error-budget.md, docs/run-folder.md)", style="dim"))
    return Group(*parts, *_timing(report, run))
