"""The figures as drawn: a one-tick peak of a decimated series is in the picture, the
plain ticks are matplotlib's picture, and the log axes' plain-text labels."""

from __future__ import annotations

import numpy as np
import pytest

from pc_host.report._figures import _DPI, _MARGINS_IN, _RC, _decade, _figure, _plain_ticks
from pc_host.report._figures import _fig6 as _fig6_figure
from pc_host.report._report import report_pass
from pc_host.runlog import RunLog, load_run
from tests.pc_host.report.synthetic import N_APPROACH, synthetic_run

# ticks: a track long enough to be decimated (Fig. 6's axis has 880 pixel columns: an
# envelope for more than 1760 rows)
_TRACK = 4900
_BASE_N = 150.0


def _fig6(tmp_path, config, spike_n: float, at: int):
    """(Fig. 6's figure, its pixels (rows, cols, RGB)) of a run whose forces are
    ``_BASE_N`` but at track row ``at`` (every leg), where they are ``_BASE_N + spike_n``."""
    import matplotlib
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    n = N_APPROACH + _TRACK
    u = np.full((n, 6), _BASE_N)
    u[N_APPROACH + at] += spike_n
    run = synthetic_run(config, u_n=u, n=n)
    log = RunLog(tmp_path / "run", config, chunk_rows=1024)
    log.telemetry(run.telemetry)
    log.close(run.meta)
    run = load_run(tmp_path / "run")
    report, series, _ = report_pass(run)
    with matplotlib.rc_context(_RC):               # as draw_figures draws it
        fig = _fig6_figure(run, report, series)
        fig.set_dpi(_DPI)
        canvas = FigureCanvasAgg(fig)
        canvas.draw()
    return fig, np.asarray(canvas.buffer_rgba())[..., :3].astype(int)


@pytest.mark.parametrize("spike_n", [600.0, -600.0, 0.0])
def test_a_one_tick_spike_of_the_force_is_drawn_to_its_peak(tmp_path, config, spike_n):
    """One tick of 4900 in the force (at a quarter of the track; the envelope has ~5.6
    ticks a pixel column): the axes' scale takes in the spike's full value and the line
    (tab:blue) is drawn to it, at its time; without it the line is a line's width."""
    fig, px = _fig6(tmp_path, config, spike_n, at=_TRACK // 4)
    ax = fig.axes[0]
    r, g, b = px[..., 0], px[..., 1], px[..., 2]
    blue = (b > 120) & (b - r > 80) & (b - g > 20)
    # columns from the axes' left edge to 40 % of the figure: the spike (at ~30 %), not
    # the legend's sample line (upper right)
    left = int(_MARGINS_IN["left"] * _DPI) + 2
    rows = np.flatnonzero(blue[:, left:int(0.4 * px.shape[1])].any(axis=1))
    if not spike_n:
        assert rows.max() - rows.min() < 5, rows
        return
    peak = _BASE_N + spike_n
    lo, hi = ax.get_ylim()
    assert lo <= peak <= hi                               # the scale takes in all of it
    _, y_px = ax.transData.transform((ax.get_xlim()[0], peak))
    tip = rows.min() if spike_n > 0 else rows.max()
    assert abs(tip - (px.shape[0] - y_px)) <= 3, (tip, px.shape[0] - y_px)   # drawn to it
    # at its time, within 10 px: a quarter of the data, inside matplotlib's margins of
    # 5 % of the data's range each side
    width_in = 9.0 - _MARGINS_IN["left"] - _MARGINS_IN["right"]
    x_in = _MARGINS_IN["left"] + (0.05 + 0.25) / 1.1 * width_in
    cols = np.flatnonzero(blue[tip])
    assert abs(cols.mean() - x_in * _DPI) < 10, cols


def test_log_axes_label_their_decades_in_plain_text():
    assert [_decade(v) for v in (1.0, 10.0, 1e4, 1e12, 0.1, 0.001)] == [
        "10⁰", "10¹", "10⁴", "10¹²", "10⁻¹", "10⁻³"]
    assert [_decade(v) for v in (2e4, 0.0, -10.0, float("nan"))] == ["", "", "", ""]


def _render(t, y, plain: bool, cols: int = 1) -> np.ndarray:
    """Two rows of ``cols`` axes of ``y`` against ``t`` (shared x, as Figs. 3-4), labelled,
    drawn with matplotlib's ticks or with ``plain_ticks``: (rows, cols, RGB)."""
    import matplotlib

    with matplotlib.rc_context(_RC):
        fig, axes = _figure(2, cols, height=1.5, width=9.0)
        for ax in axes.flat:
            ax.plot(t, y, lw=0.6)
            ax.set_ylabel("y (unit)")
        for ax in axes[-1]:
            ax.set_xlabel("t (s)")
        if plain:
            _plain_ticks(fig)
        fig.canvas.draw()
        return np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()


_T = np.linspace(0.0, 12.0, 500)


@pytest.mark.parametrize("t, y, cols", [
    (_T, np.sin(_T), 1),
    (_T, -50.0 - 20.0 * np.sin(_T), 2),                 # two columns, negative labels
    (_T, 1e-7 * np.sin(_T), 1),                         # y in scientific notation
    (_T, 1000.001 + 1e-3 * np.sin(_T), 1),              # y offset
    (_T, 3e7 * np.sin(_T), 1),
    (1e4 + _T * 1e-3, np.sin(_T), 1),                   # x offset, below the labels
    (_T * 1e7, np.sin(_T), 1),
], ids=["sine", "two-columns", "y-sci", "y-offset", "y-large", "x-offset", "x-sci"])
def test_plain_ticks_draw_what_matplotlibs_ticks_draw_pixel_for_pixel(t, y, cols):
    """Grid lines, tick marks, labels, offsets and the axis labels' places: the same
    picture as matplotlib's own ticks (MaxNLocator inside the view), bit for bit."""
    mpl_px, plain_px = _render(t, y, False, cols), _render(t, y, True, cols)
    differ = np.abs(mpl_px.astype(int) - plain_px).max(axis=2) > 0
    assert not differ.any(), f"{int(differ.sum())} pixels differ"
