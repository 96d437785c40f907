"""The figures' series of a run, gathered in the report's pass over its chunks.

``FigureSeries(spec)`` takes each chunk (``add``: the telemetry rows, their Offline and the
tracking mask of them) and keeps only each line's envelope (``pc_host.report._envelope``:
one min/max pair a pixel column of its axis), the maxima the figures' scales need, and
Fig. 3's scale of V: its memory does not depend on the run's length. What is drawn, and
against which time, is ``_figures``'s docstring.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pc_host.report._envelope import Envelope
from pc_host.report._figures import FIG_WIDTHS, axis_pixels
from pc_host.report._metrics import SumSq, _finite_rows, perturbation_rows
from pc_host.report._offline import Offline


@dataclass(frozen=True)
class SeriesSpec:
    """What the pass knows before it starts: rows of the tracking (``tracked``) and of
    them those with a known model (``tracked_modelled``), the first tracked setpoint tick,
    the period, the time offset of the trajectory (None: time since tracking began)."""

    tracked: int
    tracked_modelled: int
    first_tick: int
    period_ns: int
    offset_s: float | None


class FigureSeries:
    def __init__(self, spec: SeriesSpec):
        self.spec = spec
        px1, px2 = (axis_pixels(cols, FIG_WIDTHS[name]) for name, cols in
                    (("fig3", 1), ("fig4", 2)))
        n, nm = spec.tracked, spec.tracked_modelled
        self.fig3 = {key: Envelope(nm, px1, (6,)) for key in ("m", "dv", "g")}
        self.fig3_total = SumSq()
        self.fig4 = {key: Envelope(n, px2, (6,)) for key in ("cmd", "true", "enc")}
        self.cmd_max = np.zeros(6)
        self.truth = False
        self.s = Envelope(n, px1, (6,))
        self.u = Envelope(n, px1, (6,))
        self.ff = Envelope(n, px1, (6,))
        offset = spec.offset_s
        self.xlabel = ("time since tracking began (s)" if offset is None
                       else "trajectory time (s)")

    def time_s(self, sp_tick: np.ndarray) -> np.ndarray:
        t = (sp_tick - self.spec.first_tick) * (self.spec.period_ns * 1e-9)
        return t if self.spec.offset_s is None else t + self.spec.offset_s

    def add(self, tel: np.ndarray, off: Offline, rows: np.ndarray) -> None:
        """One chunk: telemetry ``tel``, its Offline ``off``, the tracking mask ``rows``."""
        if not rows.any():
            return
        t = self.time_s(tel["setpoint"]["tick"][rows])
        self.fig3_total.add(_finite_rows(off.total_now_n[rows]))
        m_pct, dv, g_pct, modelled = perturbation_rows(off, rows)
        t_m = self.time_s(tel["setpoint"]["tick"][modelled])
        for key, y in (("m", m_pct), ("dv", dv), ("g", g_pct)):
            self.fig3[key].add(t_m, y)
        cmd = off.pose_cmd[rows]
        truth = tel["truth_valid"][rows] == 1
        self.truth |= bool(truth.any())
        with np.errstate(invalid="ignore"):
            self.cmd_max = np.fmax(self.cmd_max, np.nanmax(np.abs(cmd), axis=0, initial=0.0))
        self.fig4["cmd"].add(t, cmd)
        self.fig4["true"].add(t, np.where(truth[:, None], tel["true_pose_m_rad"][rows] - cmd,
                                          np.nan))
        self.fig4["enc"].add(t, off.pose_enc[rows] - cmd)
        fb = tel["feedback"]
        self.s.add(t, fb["s_mps"][rows])
        self.u.add(t, fb["u_n"][rows])
        self.ff.add(t, off.feedforward_n[rows])

    def fig3_lines(self) -> dict:
        """{"m", "v", "g": (t, y (., 6))}: V as % of the leg's RMS total force."""
        rms = self.fig3_total.rms()
        scale = np.full(6, np.nan) if rms is None else np.asarray(rms)
        out = {key: self.fig3[key].result() for key in ("m", "g")}
        t, dv = self.fig3["dv"].result()
        with np.errstate(divide="ignore", invalid="ignore"):
            out["v"] = (t, 100.0 * dv / scale)
        return out
