"""The paper's Figs. 3-6 and a timing histogram of one run, as PNG files.

matplotlib is imported here only, when figures are written (the CLI starts without it), and
through ``matplotlib.figure.Figure`` (the Agg canvas, no pyplot state, no display).
Figures show the tracking phase (steps included) against the trajectory's time where it
is known (eq. 10's clock for ``paper`` / ``paper-smooth``), else the time since tracking
began; lengths in mm and um, angles in deg and mdeg (users' units). They are drawn from
what the report's pass over the run gathered (``pc_host.report._series.FigureSeries``:
envelopes of every line, the timing histograms), never from a whole run's rows.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np

from pc_host.report._ticks import plain_ticks
from pc_host.report._timing import hdr_counts
from shared.names import POSE_AXES, POSE_DISPLAY, POSE_ERROR_DISPLAY, leg_names

FIGURES = ("fig3_perturbation.png", "fig4_tracking.png", "fig5_sliding.png",
           "fig6_force.png", "timing.png")
_DPI = 110
_LEGS = leg_names("leg ")
# m or rad: a command axis whose values stay below this is zero (FK round-off is ~1e-11).
_ZERO_COMMAND = 1e-7
# inches: the figures' widths (their envelopes are sized to their axes' pixels).
FIG_WIDTHS = {"fig3": 9.0, "fig4": 11.0, "fig5": 9.0, "fig6": 9.0, "timing": 12.0}


# inches: fixed margins (left for the tick labels and the y label, top for a two-line
# title, bottom for the x label) and gaps between axes. matplotlib's constrained layout
# measured every label's extent twice more per save: 2.7 x the time of the figure itself.
_MARGINS_IN = {"left": 0.85, "right": 0.15, "top": 0.75, "bottom": 0.5}
_GAP_IN = {"h": 0.3, "w": 1.05}


# Ticks (with their grid lines) per axis at most: each tick is three lines and two labels
# that matplotlib builds at every save (its marker deep-copied), the largest fixed cost of
# the figures (the 20 axes' default 7-11 each were 40 % of the save).
_X_TICKS, _Y_TICKS = 8, 4
# zlib level of the PNGs: level 1 encodes the figures (flat colours, thin lines) ~4 x faster
# than the default 6 for files ~1.3 x larger.
_PNG = {"compress_level": 1}
# matplotlib's settings while the figures are built and saved. A title at a fixed height
# (axes.titley): left free, each axes measured its tick labels at every save to lift its
# title clear of any at the top (there are none). Glyphs unhinted: FreeType's hinting was
# 30 % of each label's drawing (~1.6 ms a label, ~150 labels), for outlines a fraction of
# a pixel softer. Lines simplified to a pixel (1/9 by default): Agg's rasterization of
# the envelopes -22 %; a turn of a pixel or more stays, so does every peak.
_RC = {"axes.titley": 1.0, "text.hinting": "no_hinting", "path.simplify_threshold": 1.0}
# inches: from an axes' lower edge to its x label's top (the tick, its pad, one line of
# tick labels and the label's pad: where matplotlib's own placement puts it). Fixed, as
# left free every axes measured its tick labels (and its shared axes') again at each save.
_XLABEL_IN = 0.30


@functools.cache
def _in_view_locator():
    """matplotlib's MaxNLocator with the ticks inside the view only (a class made at the
    first call: matplotlib is imported when figures are drawn). matplotlib builds a tick
    (three lines, two labels) for every location a locator gives, drawn or not, and
    MaxNLocator gives one beyond each end (71 of the 265 ticks the figures built)."""
    from matplotlib.ticker import MaxNLocator

    class InView(MaxNLocator):
        def __call__(self):
            locs = super().__call__()
            lo, hi = sorted(self.axis.get_view_interval())
            tol = (hi - lo) * 1e-9
            return locs[(locs >= lo - tol) & (locs <= hi + tol)]

    return InView


def _figure(rows: int, cols: int = 1, height: float = 2.0, width: float = 9.0,
            sharex: bool = True):
    """(figure, axes (rows, cols)) with fixed margins."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.transforms import ScaledTranslation

    h_in = 0.8 + height * rows
    # at the PNGs' dpi on an Agg canvas: the renderer that measures the tick labels
    # (plain_ticks) is the one that draws them, and keeps their metrics
    fig = Figure(figsize=(width, h_in), dpi=_DPI)
    FigureCanvasAgg(fig)
    m = _MARGINS_IN
    axes_h = (h_in - m["top"] - m["bottom"]) / rows
    axes_w = (width - m["left"] - m["right"]) / cols
    fig.subplots_adjust(left=m["left"] / width, right=1 - m["right"] / width,
                        bottom=m["bottom"] / h_in, top=1 - m["top"] / h_in,
                        hspace=(_GAP_IN["h"] + (0 if sharex else 0.35)) / axes_h,
                        wspace=_GAP_IN["w"] / axes_w)
    axes = fig.subplots(rows, cols, sharex=sharex, squeeze=False)
    in_view = _in_view_locator()
    for ax in axes.flat:
        ax.xaxis.set_label_coords(0.5, 0.0, transform=ax.transAxes + ScaledTranslation(
            0.0, -_XLABEL_IN, fig.dpi_scale_trans))
        ax.grid(True, alpha=0.3)
        ax.xaxis.set_major_locator(in_view(_X_TICKS // cols, steps=[1, 2, 2.5, 5, 10]))
        ax.yaxis.set_major_locator(in_view(_Y_TICKS, steps=[1, 2, 2.5, 5, 10]))
    return fig, axes


def _plain_ticks(fig) -> None:
    """``fig``'s ticks drawn as a few artists an axes (``_ticks.plain_ticks``), once its
    data is in: ``_figure``'s numbers of ticks, x labels on the last row of shared axes."""
    for ax in fig.axes:
        spec = ax.get_subplotspec()
        shared = len(ax.get_shared_x_axes().get_siblings(ax)) > 1
        plain_ticks(ax, _X_TICKS // spec.get_gridspec().ncols, _Y_TICKS,
                    x_labels=spec.is_last_row() or not shared)


def axis_pixels(cols: int, width: float) -> int:
    """The width in pixels of one axis of a figure ``width`` inches wide with ``cols``
    columns (``_figure``'s layout): an envelope's buckets."""
    axes_w = (width - _MARGINS_IN["left"] - _MARGINS_IN["right"]) / cols
    return int((axes_w - _GAP_IN["w"] * (cols - 1) / cols) * _DPI)


def _typical_leg(report: dict) -> int:
    """The leg whose sliding function went farthest from zero (the honest "typical" one)."""
    s = [-1.0 if v is None else v for v in report.get("sliding_max_abs_mps") or []]
    return int(np.argmax(s)) if s else 0


def _fig3(series):
    lines = series.fig3_lines()
    fig, axes = _figure(3, width=FIG_WIDTHS["fig3"])
    labels = ("M: row norm ||dM_j|| / ||M_j||", "V: |dV_j| / RMS total force of leg j",
              "G: |dG_j| / max_k |G_k|")
    for ax, key, label in zip(axes[:, 0], ("m", "v", "g"), labels):
        te, ye = lines[key]
        for j in range(6):
            ax.plot(te, ye[:, j], lw=0.6, label=_LEGS[j])
        ax.set_ylabel("perturbation (%)")
        ax.set_title(label, fontsize=9, loc="left")
    axes[0, 0].legend(ncol=6, fontsize=7, loc="upper right")
    axes[-1, 0].set_xlabel(series.xlabel)
    fig.suptitle("Fig. 3: perturbation of the nominal M, V, G caused by time-delayed data\n"
                 "(the model used against the model at the tick's own feedback; V relative "
                 "to the leg's total force, as V itself passes near zero)", fontsize=9)
    return fig


def _fig4(series):
    fig, axes = _figure(6, 2, height=1.5, width=FIG_WIDTHS["fig4"])
    tc, cmd_e = series.fig4["cmd"].result()
    te, true_e = series.fig4["true"].result()
    _, enc_e = series.fig4["enc"].result()
    for i, axis in enumerate(POSE_AXES):
        (kc, uc), (ke, ue) = POSE_DISPLAY[i], POSE_ERROR_DISPLAY[i]
        axes[i, 0].plot(tc, kc * cmd_e[:, i], lw=0.8, color="k")
        if not series.cmd_max[i] > _ZERO_COMMAND:
            axes[i, 0].set_ylim(-1.0, 1.0)     # a zero command, not its FK round-off
        axes[i, 0].set_ylabel(f"{axis} ({uc})")
        if series.truth:
            axes[i, 1].plot(te, ke * true_e[:, i], lw=0.6, label="true pose")
        axes[i, 1].plot(te, ke * enc_e[:, i], lw=0.6, ls="--", label="FK of encoders")
        axes[i, 1].set_ylabel(f"error {axis} ({ue})")
    axes[0, 0].set_title("command", fontsize=9)
    axes[0, 1].set_title("tracking error (pose - command)", fontsize=9)
    axes[0, 1].legend(fontsize=7, loc="upper right")
    for ax in axes[-1]:
        ax.set_xlabel(series.xlabel)
    fig.suptitle("Fig. 4: command displacements and tracking errors", fontsize=10)
    return fig


def _fig5(run, report, series):
    j = _typical_leg(report)
    t, s = series.s.result()
    s_o = run.config.control.s_o_mps
    fig, axes = _figure(1, height=3.5, width=FIG_WIDTHS["fig5"])
    ax = axes[0, 0]
    ax.axhspan(-s_o, s_o, color="tab:green", alpha=0.12, label=f"boundary layer +-{s_o:g} m/s")
    ax.axhline(s_o, color="tab:green", lw=0.8, ls="--")
    ax.axhline(-s_o, color="tab:green", lw=0.8, ls="--")
    ax.plot(t, s[:, j], lw=0.6, color="tab:blue",
            label=f"s = e_dot + lambda e, {_LEGS[j]}")
    ax.set_ylabel("sliding function s (m/s)")
    ax.set_xlabel(series.xlabel)
    ax.legend(fontsize=8, loc="upper right")
    share = report.get("sliding_inside_boundary_fraction") or [None] * 6
    inside = "" if share[j] is None else f": {100 * share[j]:.2f} % of ticks inside"
    fig.suptitle(f"Fig. 5: sliding function of {_LEGS[j]} (farthest from zero of the six) "
                 f"and its boundary layer{inside}", fontsize=10)
    return fig


def _fig6(run, report, series):
    j = _typical_leg(report)
    t, u = series.u.result()
    t_ff, ff = series.ff.result()
    fig, axes = _figure(1, height=3.5, width=FIG_WIDTHS["fig6"])
    ax = axes[0, 0]
    ax.plot(t, u[:, j], lw=0.7, label="control force u (after the limit)")
    ax.plot(t_ff, ff[:, j], lw=0.7, ls="--",
            label="nominal feed-forward M l_dd_d + V + G (model used)")
    ax.set_ylabel(f"force of {_LEGS[j]} (N)")
    ax.set_xlabel(series.xlabel)
    ax.legend(fontsize=8, loc="upper right")
    peak = run.config.actuator.force_peak_n
    fig.suptitle(f"Fig. 6: control force of {_LEGS[j]} against the nominal feed-forward "
                 f"(drive peak {peak:g} N)", fontsize=10)
    return fig


_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def _decade(value: float, _pos=None) -> str:
    """A log axis's label "10" with its exponent in superscript digits (plain text: the
    default labels are mathtext, whose parser costs ~0.1 s at its first use)."""
    if not value > 0:
        return ""
    exponent = np.log10(value)
    if abs(exponent - round(exponent)) > 1e-9:
        return ""
    return "10" + str(int(round(exponent))).translate(_SUPERSCRIPT)


def _timing(run, timing):
    """The histograms of the report's pass (HdrHistogram bins, 3 significant digits, drawn
    in 100 bins between their extremes as a histogram of every tick would be)."""
    from matplotlib.ticker import FuncFormatter, LogLocator, MaxNLocator, NullLocator

    fig, axes = _figure(1, 3, height=3.0, width=FIG_WIDTHS["timing"], sharex=False)
    for ax, key, what in ((axes[0, 0], "lateness_ns", "tick lateness"),
                          (axes[0, 1], "exec_ns", "DSP compute (read -> write)")):
        values, counts = hdr_counts(timing.hist[key])
        # stepfilled: one polygon, where the default bars draw 100 patches
        ax.hist(values * 1e-3, bins=100, weights=counts, log=True, histtype="stepfilled")
        lo, hi = ax.get_ylim()
        if np.floor(np.log10(hi)) > np.ceil(np.log10(lo)):
            # two decades or more in view: those alone, labelled in plain text (the minor
            # ticks of a log axis, 8 a decade, were a third of the figure's ticks); less
            # than that keeps matplotlib's labelled minor ticks
            ax.yaxis.set_major_locator(LogLocator(numticks=_Y_TICKS + 2))
            ax.yaxis.set_major_formatter(FuncFormatter(_decade))
            ax.yaxis.set_minor_locator(NullLocator())
        ax.set_xlabel(f"{what} (us)")
        ax.set_ylabel("ticks")
    ages, counts = hdr_counts(timing.hist["model_age_ticks"])
    axes[0, 2].bar(ages, counts)
    axes[0, 2].set_xlabel("model age at the DSP (ticks)")
    axes[0, 2].set_ylabel("ticks (RUNNING)")
    axes[0, 2].xaxis.set_major_locator(MaxNLocator(integer=True))
    virtual = " (lock-step: virtual time, no lateness)" if run.meta.get("mode") == "lockstep" \
        else ""
    fig.suptitle(f"Timing: lateness and compute time of every tick, model age{virtual}",
                 fontsize=10)
    return fig


def draw_figures(run, report: dict, series, timing, folder: str | Path) -> list[Path]:
    """Write ``FIGURES`` into ``folder`` (PNG) from the pass's ``series`` (FigureSeries) and
    ``timing`` (Timing); the paths written, in that order."""
    import matplotlib

    folder = Path(folder)
    paths = []
    with matplotlib.rc_context(_RC):
        figures = (_fig3(series), _fig4(series), _fig5(run, report, series),
                   _fig6(run, report, series), _timing(run, timing))
        for fig in figures[:4]:           # linear axes of MaxNLocator's ticks
            _plain_ticks(fig)
        for name, fig in zip(FIGURES, figures):
            path = folder / name
            fig.savefig(path, dpi=_DPI, pil_kwargs=_PNG)
            paths.append(path)
    return paths
