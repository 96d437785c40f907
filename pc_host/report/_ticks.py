"""The ticks of the figures' linear axes, drawn as a few artists an axes.

matplotlib builds a ``Tick`` for every tick location of every axis at each save (three
Line2D and two Text, their properties copied from the first tick, markers deep-copied),
drawn or not: ~10 ms of the ~35 ms an axes of the figures cost. ``plain_ticks(ax, ...)``,
called once an axes' data is in, draws what those ticks drew: grid lines (one
LineCollection), tick marks (one line of tick markers a side), labels and the
formatter's offset (Text), from matplotlib's own locator (``MaxNLocator`` inside the
view) and formatter (``ScalarFormatter``: its precision, unicode minus, offset and
scientific notation), and places the y label where matplotlib would (clear of
the widest label). Sizes and colours are matplotlib's rcParams (``xtick.*``, ``ytick.*``,
``grid.*``, ``axes.labelpad``).
"""

from __future__ import annotations

_STEPS = [1, 2, 2.5, 5, 10]


def _locations(lo: float, hi: float, bins: int):
    """MaxNLocator's tick locations of the view [lo, hi] inside it (it gives one beyond
    each end)."""
    import numpy as np
    from matplotlib.ticker import MaxNLocator

    locs = MaxNLocator(bins, steps=_STEPS).tick_values(lo, hi)
    lo, hi = sorted((lo, hi))
    tol = (hi - lo) * 1e-9
    return np.asarray(locs[(locs >= lo - tol) & (locs <= hi + tol)])


def plain_ticks(ax, x_bins: int, y_bins: int, x_labels: bool = True,
                grid_alpha: float = 0.3) -> None:
    """Ticks, grid lines, labels of ``ax``'s x (``x_labels``: with labels, else marks and
    grid lines only, as under a shared axis) and y axes at most ``x_bins`` / ``y_bins``
    intervals, in place of matplotlib's (its locators set to none); its data must be in
    (the limits are read)."""
    import matplotlib as mpl
    from matplotlib import markers
    from matplotlib.collections import LineCollection
    from matplotlib.lines import Line2D
    from matplotlib.ticker import NullLocator, ScalarFormatter
    from matplotlib.transforms import ScaledTranslation, blended_transform_factory

    rc = mpl.rcParams
    fig = ax.figure
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    xs, ys = _locations(x0, x1, x_bins), _locations(y0, y1, y_bins)
    # formatters of their own: the axes' would keep the offset they found and draw it too
    x_fmt, y_fmt = ScalarFormatter(), ScalarFormatter()
    x_fmt.set_axis(ax.xaxis)
    y_fmt.set_axis(ax.yaxis)
    x_text = x_fmt.format_ticks(xs) if x_labels else []
    x_offset = x_fmt.get_offset() if x_labels else ""
    y_text, y_offset = y_fmt.format_ticks(ys), y_fmt.get_offset()
    for axis in (ax.xaxis, ax.yaxis):
        axis.set_major_locator(NullLocator())
        axis.set_minor_locator(NullLocator())
    x_blend = blended_transform_factory(ax.transData, ax.transAxes)
    y_blend = blended_transform_factory(ax.transAxes, ax.transData)
    grid = dict(colors=rc["grid.color"], linewidths=rc["grid.linewidth"],
                linestyles=rc["grid.linestyle"], alpha=grid_alpha, zorder=1.5)
    ax.add_collection(LineCollection([[(x, 0.0), (x, 1.0)] for x in xs], transform=x_blend,
                                     **grid), autolim=False)
    ax.add_collection(LineCollection([[(0.0, y), (1.0, y)] for y in ys], transform=y_blend,
                                     **grid), autolim=False)
    for locs, marker, blend, axis in ((xs, markers.TICKDOWN, x_blend, "xtick"),
                                      (ys, markers.TICKLEFT, y_blend, "ytick")):
        at = (locs, [0.0] * len(locs)) if axis == "xtick" else ([0.0] * len(locs), locs)
        ax.add_artist(Line2D(*at, transform=blend, linestyle="none", marker=marker,
                             markersize=rc[f"{axis}.major.size"],
                             markeredgewidth=rc[f"{axis}.major.width"],
                             color=rc[f"{axis}.color"], clip_on=False, zorder=2.01))

    def gap(axis: str) -> float:
        """inches from the spine to the tick labels: the tick and its pad"""
        return (rc[f"{axis}.major.size"] + rc[f"{axis}.major.pad"]) / 72

    down = ScaledTranslation(0.0, -gap("xtick"), fig.dpi_scale_trans)
    x_texts = [ax.text(x, 0.0, text, transform=x_blend + down, ha="center", va="top",
                       fontsize=rc["xtick.labelsize"], color=_label_colour(rc, "xtick"))
               for x, text in zip(xs, x_text)]
    left = ScaledTranslation(-gap("ytick"), 0.0, fig.dpi_scale_trans)
    y_texts = [ax.text(0.0, y, text, transform=y_blend + left, ha="right",
                       va="center_baseline", fontsize=rc["ytick.labelsize"],
                       color=_label_colour(rc, "ytick"))
               for y, text in zip(ys, y_text)]
    # where matplotlib puts the rest, from the labels' extents (measured by the renderer
    # that draws them, which keeps their metrics): the y label clear of the widest y
    # label, the offsets 3 pt beyond the axes or the labels
    renderer = fig.canvas.get_renderer()
    widest = max((t.get_window_extent(renderer).width for t in y_texts), default=0.0)
    ax.yaxis.set_label_coords(0.0, 0.5, transform=ax.transAxes + ScaledTranslation(
        -(gap("ytick") + rc["axes.labelpad"] / 72 + widest / fig.dpi), 0.0,
        fig.dpi_scale_trans))
    if y_offset:
        ax.text(0.0, 1.0, y_offset, transform=ax.transAxes + ScaledTranslation(
            0.0, 3 / 72, fig.dpi_scale_trans), ha="left", va="baseline",
            fontsize=rc["ytick.labelsize"], color=_label_colour(rc, "ytick"))
    if x_offset:
        below = ax.bbox.y0 - min((t.get_window_extent(renderer).y0 for t in x_texts),
                                 default=ax.bbox.y0)
        ax.text(1.0, 0.0, x_offset, transform=ax.transAxes + ScaledTranslation(
            0.0, -(below / fig.dpi + 3 / 72), fig.dpi_scale_trans), ha="right", va="top",
            fontsize=rc["xtick.labelsize"], color=_label_colour(rc, "xtick"))


def _label_colour(rc, axis: str):
    """``xtick`` / ``ytick``'s label colour (``labelcolor``, which may inherit the ticks')."""
    colour = rc[f"{axis}.labelcolor"]
    return rc[f"{axis}.color"] if colour == "inherit" else colour
