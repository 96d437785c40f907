"""What the live dashboard shows, and nothing else: fed like a run-log sink, rendered on demand.

``DashboardState`` keeps the latest telemetry row, the last second of ticks (``TickWindow``),
the PC's latest status and the counts of what was lost; ``render()`` turns a snapshot of
that into a rich renderable and ``log_line()`` into one plain line. No clock, no I/O, no
thread: the shell (``LiveDashboard``, ``spm monitor``, ``spm run``) feeds it and decides
when to draw.
"""

from __future__ import annotations

import numpy as np
from rich.console import Group
from rich.text import Text

from pc_host.dashboard._window import TickWindow, WindowStats
from shared.clock import seconds_to_ticks
from shared.names import leg_label
from shared.records import N_LEGS, TELEMETRY
from shared.servo_states import ServoState, split_names, state_name

WINDOW_S = 1.0          # the span of the windowed figures (lateness, |e|, peak |u|)
NEAR_LIMIT = 0.9        # a peak force at this share of the limit is flagged "near limit"
_SEP = " │ "
# Lines cropped at the terminal's width, never wrapped: rich's word wrapping was most of a
# redraw's cost (about 3 of 4 ms), and a wrapped table is unreadable anyway.
_NO_WRAP = {"no_wrap": True, "overflow": "crop"}

_ON_PLAN = frozenset(int(s) for s in (ServoState.ARMED, ServoState.RUNNING, ServoState.HOLD))
_STATE_STYLE = {ServoState.RUNNING: "bold green", ServoState.ARMED: "yellow",
                ServoState.HOLD: "bold yellow", ServoState.STOPPING: "yellow",
                ServoState.FAULT: "bold red"}


class DashboardState:
    """The dashboard's data. ``telemetry``/``dynamics`` are the run-log sink's interface
    (cheap, they copy what they keep); ``pc_status`` takes the PC's status dict (PcHost's, or
    the zenoh status payload) and the telemetry ring's lost count."""

    def __init__(self, config, window_s: float = WINDOW_S):
        self.force_limit_n = float(config.machine.actuator.force_peak_n)
        self.s_o_mps = float(config.control.s_o_mps)
        self.period_ns = int(config.dsp.period_ns)
        self.window = TickWindow(max(1, seconds_to_ticks(window_s, self.period_ns)))
        self.window_s = self.window.size * self.period_ns / 1e9
        self.latest: np.ndarray | None = None      # the last TELEMETRY row (a copy)
        self.rows = 0               # telemetry rows received
        self.missing_ticks = 0      # ticks skipped between the rows received (any cause)
        self.restarts = 0           # times the tick went backwards (a new DSP run)
        self.lost = 0               # the ring's own count of rows it dropped
        self.status: dict = {}
        self.models = 0
        self.models_invalid = 0
        self.presence: bool | None = None   # the emulator's liveliness (None: not watched)

    # ---- feeding ------------------------------------------------------------------------------
    def telemetry(self, rows: np.ndarray) -> None:
        """rows: TELEMETRY rows (1-d) in tick order, as drained or received."""
        if rows.size == 0:
            return
        if rows.dtype != TELEMETRY:
            raise TypeError(f"dashboard telemetry: found {rows.dtype}, expected TELEMETRY rows")
        ticks = rows["feedback"]["tick"]
        first = int(ticks[0])
        if self.latest is not None:
            last = int(self.latest["feedback"]["tick"])
            if first <= last:           # a new DSP run counts from 0 again
                self.window.clear()
                self.restarts += 1
            else:
                self.missing_ticks += first - last - 1
        steps = np.diff(ticks)
        self.missing_ticks += int((steps[steps > 1] - 1).sum())
        self.window.add(rows)
        self.latest = rows[-1].copy()
        self.rows += rows.size

    def dynamics(self, rows: np.ndarray) -> None:
        """rows: DYNAMICS rows (1-d, or one 0-d record) the PC computed."""
        rows = np.atleast_1d(rows)
        if rows.size == 0:
            return
        self.models += rows.size
        self.models_invalid += int((rows["valid"] == 0).sum())

    def pc_status(self, status: dict, lost: int) -> None:
        """status: the PC's status dict (state, dsp_tick, last_tick, phases, cycle_ns, ...);
        lost: telemetry rows the ring dropped so far."""
        self.status = dict(status)
        self.lost = int(lost)

    def set_presence(self, alive: bool | None) -> None:
        """Whether the emulator's liveliness token is seen (``spm monitor``)."""
        self.presence = alive

    # ---- what is shown ------------------------------------------------------------------------
    def tick(self) -> int | None:
        """The latest DSP tick known: the telemetry's, else the PC status's."""
        if self.latest is not None:
            return int(self.latest["feedback"]["tick"])
        t = self.status.get("dsp_tick")
        return None if t is None else int(t)

    def phase(self) -> tuple[str, float] | None:
        """(phase name, progress 0..1 of the whole plan) at the latest tick, from the PC's
        phase tick ranges; None before the PC said, once it said the run ended (its status
        state no longer "running"), and while the servo follows no plan (the latest row's
        state not ARMED, RUNNING or HOLD: stopped, its ticks go on past the plan's)."""
        phases, tick = self.status.get("phases") or {}, self.tick()
        if not phases or tick is None or self.status.get("state", "running") != "running":
            return None
        if self.latest is not None and int(self.latest["feedback"]["state"]) not in _ON_PLAN:
            return None
        start = min(a for a, _ in phases.values())
        end = max(int(self.status.get("last_tick", 0)), max(b for _, b in phases.values()))
        name = next((n for n, (a, b) in phases.items() if a <= tick <= b),
                    "before" if tick < start else "after")
        return name, min(1.0, max(0.0, (tick - start) / max(1, end - start)))

    def faults(self) -> tuple[list[str], list[str]]:
        """(the faults, the warnings) latched in the latest row, by name: a warning
        (MODEL_STALE, OVERRUN) is not shown as a fault."""
        return (([], []) if self.latest is None
                else split_names(int(self.latest["feedback"]["faults"])))

    def force_flags(self, w: WindowStats) -> list[str]:
        """Per leg: "AT LIMIT" (the law asked for the peak force or more), "near limit" (a
        peak at NEAR_LIMIT of it or more), or ""."""
        lim = self.force_limit_n
        return ["AT LIMIT" if max(r, u) >= lim else "near limit" if u >= NEAR_LIMIT * lim
                else "" for u, r in zip(w.u_peak_n.tolist(), w.u_request_peak_n.tolist())]

    def render(self):
        """A rich renderable of the present state (a snapshot: later data do not change it)."""
        w = self.window.stats()
        return Group(self._header(), self._timing(w), self._legs(w))

    def _header(self) -> Text:
        t = Text(**_NO_WRAP)
        if self.presence is not None:
            t.append("emulator present  " if self.presence else "emulator absent  ",
                     style="green" if self.presence else "bold red")
        if self.latest is None:
            t.append("waiting for telemetry", style="dim")
        else:
            state = int(self.latest["feedback"]["state"])
            t.append(state_name(state), style=_STATE_STYLE.get(state, "dim"))
            faults, warnings = self.faults()
            t.append("  faults: ")
            t.append(", ".join(faults) if faults else "none", style="bold red" if faults else "")
            if warnings:
                t.append("  warnings: ")
                t.append(", ".join(warnings), style="yellow")
            t.append(f"  tick {self.tick()}")
        where = self.phase()
        if where is not None:
            t.append(f"  phase {where[0]} {100 * where[1]:.0f} %")
        if self.status.get("state"):
            t.append(f"  PC: {self.status['state']}")
        return t

    def _timing(self, w: WindowStats) -> Text:
        c = self.status.get("cycle_ns") or {}
        last = self.latest["status"] if self.latest is not None else None
        age = "-" if last is None or int(last["model_tick"]) < 0 else \
            f"{int(last['model_age_ticks'])}"
        lines = [
            f"last {self.window_s:g} s: lateness p99 {w.lateness_p99_ns / 1e3:.1f} us, max "
            f"{w.lateness_max_ns / 1e3:.1f} us; overruns "
            f"{'-' if last is None else int(last['overruns'])}",
            (f"PC cycle p50 {c['p50'] / 1e3:.1f} us, p99 {c['p99'] / 1e3:.1f} us; " if
             "p99" in c and "p50" in c else "PC cycle -; ") +
            f"model age {age} ticks (max {max(w.model_age_max_ticks, 0)}); FIFO "
            f"{'-' if last is None else int(last['fifo_level'])} (min {w.fifo_min})"
            + self._models(),
            f"telemetry {self.rows} rows, {self.missing_ticks} ticks missing, "
            f"{self.lost} lost in the ring",
        ]
        t = Text("\n".join(lines), **_NO_WRAP)
        if self.lost or self.missing_ticks:
            t.stylize("yellow", len(lines[0]) + len(lines[1]) + 2)
        return t

    def _models(self) -> str:
        """"; models N (K not valid)" from the dynamics sink, else the PC status's count."""
        if self.models:
            bad = f" ({self.models_invalid} not valid)" if self.models_invalid else ""
            return f"; models {self.models}{bad}"
        n = self.status.get("models")
        return "" if n is None else f"; models {int(n)}"

    def _legs(self, w: WindowStats) -> Text:
        # Fixed-width columns in one Text, not a rich Table: a Table of 7 rows costs about
        # 10 ms to lay out and draw here, the Text under 1 ms (the PC's loop draws it).
        win = f"{self.window_s:g} s"
        heads = ("leg", "e mm", f"max |e| {win} mm", "u N", f"peak |u| {win} N", "of limit",
                 "max |s|/s_o")
        widths = [max(len(h), 9) for h in heads]
        widths[0] = 3
        t = Text(_SEP.join(h.rjust(n) for h, n in zip(heads, widths)) + "\n", **_NO_WRAP)
        t.stylize("bold", 0, len(t) - 1)
        fb = self.latest["feedback"] if self.latest is not None else None
        for i, flag in enumerate(self.force_flags(w)):
            style = "bold red" if flag == "AT LIMIT" else "yellow" if flag else ""
            cells = (str(leg_label(i)),
                     "-" if fb is None else f"{fb['e_m'][i] * 1e3:+.4f}",
                     f"{w.e_max_m[i] * 1e3:.4f}",
                     "-" if fb is None else f"{fb['u_n'][i]:+.1f}",
                     f"{w.u_peak_n[i]:.1f}",
                     f"{100 * w.u_peak_n[i] / self.force_limit_n:.0f} %",
                     f"{w.s_max_mps[i] / self.s_o_mps:.2f}")
            line = [c.rjust(n) for c, n in zip(cells, widths)]
            t.append(_SEP.join(line[:5]) + _SEP)
            t.append(line[5], style=style)
            t.append(_SEP + line[6] + _SEP)
            t.append(flag, style=style)
            t.append("\n" if i < N_LEGS - 1 else "")
        return t

    def log_line(self) -> str:
        """One plain line of the same figures, for a log (stdout not a terminal)."""
        presence = "" if self.presence is None else "present " if self.presence else "absent "
        if self.latest is None:
            return presence + "waiting for telemetry"
        w = self.window.stats()
        faults, warnings = self.faults()
        head = (f"{presence}{state_name(int(self.latest['feedback']['state']))} tick "
                f"{self.tick()}" + (f" faults {','.join(faults)}" if faults else "")
                + (f" warnings {','.join(warnings)}" if warnings else ""))
        where = self.phase()
        if where is not None:
            head += f" phase {where[0]} {100 * where[1]:.0f}%"
        c = self.status.get("cycle_ns") or {}
        legs = ",".join(f"{leg_label(i)}:{f}" for i, f in enumerate(self.force_flags(w)) if f)
        worst_e, worst_u = int(np.argmax(w.e_max_m)), int(np.argmax(w.u_peak_n))
        st = self.latest["status"]
        parts = [
            head,
            f"late p99 {w.lateness_p99_ns / 1e3:.1f} us max {w.lateness_max_ns / 1e3:.1f} us",
            f"overruns {int(st['overruns'])}",
            "cycle p99 " + (f"{c['p99'] / 1e3:.1f} us" if "p99" in c else "-"),
            f"age max {max(w.model_age_max_ticks, 0)}",
            f"fifo {int(st['fifo_level'])}",
            f"max|e| {w.e_max_m[worst_e] * 1e3:.4f} mm leg {leg_label(worst_e)}",
            f"peak|u| {w.u_peak_n[worst_u]:.0f} N leg {leg_label(worst_u)} of "
            f"{self.force_limit_n:.0f}" + (f" ({legs})" if legs else ""),
            f"missing {self.missing_ticks} lost {self.lost}",
        ]
        return " | ".join(parts)
