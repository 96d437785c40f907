"""report.md of a soak: the figures of soak.json in tables (OSADL / cyclictest style:
p50 .. p99.99 and max, missed deadlines beside the floor) and four PNGs, opened offline.

Every figure is drawn from the aggregate's bounded data (histograms, the interval series,
one row per repetition): its cost does not grow with the soak's length.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from shared.host_steal import describe_pauses
from shared.latency import histogram_of

FIGURES = ("soak_timing.png", "soak_intervals.png", "soak_resources.png",
           "soak_tracking.png")
REPORT_FILE = "report.md"
_DPI = 100


def _us(ns) -> str:
    return "-" if ns is None else f"{ns / 1e3:,.1f}"


def _num(x, fmt: str = "{:.3g}") -> str:
    return "-" if x is None else fmt.format(x)


def _figure(rows: int, cols: int = 1, height: float = 2.0, width: float = 9.0):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, 0.8 + height * rows), layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False, sharex=cols == 1)
    for ax in axes.flat:
        ax.grid(True, alpha=0.3)
    return fig, axes


def _recorded(row: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    h = histogram_of(row)
    pairs = [(it.value_iterated_to, it.count_at_value_iterated_to)
             for it in h.get_recorded_iterator()]
    if not pairs:
        return np.zeros(0), np.zeros(0)
    v, c = np.array(pairs, dtype=float).T
    return v, c


# us: the histograms' figure bins, log-spaced from 1 ns to 100 ms (OSADL's plots are
# linear in us; a log axis shows the 0.1 us spin-paced wake-ups and the 10 ms stalls at once).
_BINS_US = np.geomspace(1e-3, 1e5, 161)


def _binned(ax, row: np.ndarray, label: str, **style) -> None:
    v, c = _recorded(row)
    if len(v):
        counts, edges = np.histogram(v / 1e3, _BINS_US, weights=c)
        counts = np.where(counts > 0, counts, np.nan)
        ax.step(edges[:-1], counts, where="post", label=label, **style)


def _log_axes(ax, xlabel: str) -> None:
    from matplotlib.ticker import NullFormatter

    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xlabel(xlabel)
    ax.set_ylabel("ticks")


def _timing_figure(aggregate, floor_row):
    fig, axes = _figure(1, 2, height=3.5, width=12)
    ax = axes[0, 0]
    _binned(ax, aggregate.total["lateness_raw_ns"], "servo, as logged", lw=1.6, alpha=0.6)
    _binned(ax, aggregate.total["lateness_ns"], "servo, corrected for coordinated omission",
            lw=0.8, color="k")
    if floor_row is not None:
        _binned(ax, floor_row, "floor (cyclictest, between repetitions)", lw=0.8)
    _log_axes(ax, "tick lateness (us)")
    ax.legend(fontsize=7)
    _binned(axes[0, 1], aggregate.total["exec_ns"], "DSP compute", lw=0.8)
    _log_axes(axes[0, 1], "DSP compute, read -> write (us)")
    fig.suptitle("Latency histograms of the soak (log-spaced bins)", fontsize=10)
    return fig


def _intervals_figure(series: dict):
    t = np.asarray(series["end_s"]) / 60.0
    panels = (("lateness_max_ns", 1e-3, "lateness max (us)"),
              ("exec_max_ns", 1e-3, "compute max (us)"),
              ("pc_compute_max_ns", 1e-3, "PC model max (us)"),
              ("model_age_max_ticks", 1.0, "model age max (ticks)"),
              ("fifo_min", 1.0, "FIFO min fill"),
              ("overruns", 1.0, "missed deadlines"))
    fig, axes = _figure(len(panels), height=1.4)
    for ax, (key, scale, label) in zip(axes[:, 0], panels):
        y = np.asarray(series[key], dtype=float)
        y = np.where(y < 0, np.nan, y * scale)
        ax.plot(t, y, ".-", ms=2, lw=0.6)
        ax.set_ylabel(label, fontsize=8)
    axes[-1, 0].set_xlabel("time since the soak began (min)")
    fig.suptitle("Per-interval maxima (one point an interval)", fontsize=10)
    return fig


def _resources_figure(series: dict, reps: list[dict]):
    t = np.asarray(series["end_s"]) / 60.0
    rest = [r["rest"] for r in reps if r.get("rest")]
    rest_t = np.array([x["t_s"] for x in rest], dtype=float) / 60.0
    fig, axes = _figure(2, height=2.0)
    for who in ("dsp", "pc"):
        rss = np.asarray(series[f"{who}_rss_b"], dtype=float)
        fds = np.asarray(series[f"{who}_fds"], dtype=float)
        line, = axes[0, 0].plot(t, np.where(rss < 0, np.nan, rss / 2**20), lw=0.8,
                                label=f"{who.upper()} process")
        if len(rest):
            at_rest = np.array([x.get(f"{who}_rss_b") or np.nan for x in rest], dtype=float)
            axes[0, 0].plot(rest_t, at_rest / 2**20, "o", ms=2.5, color=line.get_color(),
                            label=f"{who.upper()} at rest (judged)")
        axes[1, 0].plot(t, np.where(fds < 0, np.nan, fds), lw=0.8, label=who.upper())
    axes[0, 0].set_ylabel("RSS (MiB)")
    axes[1, 0].set_ylabel("open descriptors")
    axes[0, 0].legend(fontsize=7)
    axes[0, 0].axvline(1.0, color="k", lw=0.5, ls=":")
    axes[1, 0].set_xlabel("time since the soak began (min)")
    fig.suptitle("Resident memory and descriptors (the dotted line: the first minute)",
                 fontsize=10)
    return fig


def _tracking_figure(reps: list[dict]):
    fig, axes = _figure(1, height=3.0)
    ax = axes[0, 0]
    idx = [r["index"] for r in reps if r.get("tracking_rms_m") is not None]
    rms = [r["tracking_rms_m"] * 1e6 for r in reps if r.get("tracking_rms_m") is not None]
    mx = [r["tracking_max_m"] * 1e6 for r in reps if r.get("tracking_rms_m") is not None]
    ax.plot(idx, rms, "o-", ms=3, label="RMS")
    ax.plot(idx, mx, "s--", ms=3, label="max")
    bad = [r["index"] for r in reps if r["exit_code"] != 0]
    for i in bad:
        ax.axvline(i, color="tab:red", lw=0.8, alpha=0.6)
    ax.set_xlabel("repetition (red: held or faulted)")
    ax.set_ylabel("leg error from the truth (um)")
    ax.legend(fontsize=7)
    fig.suptitle("Tracking error per repetition (true_l - l_d over the track phase)",
                 fontsize=10)
    return fig


def _quantile_rows(timing: dict) -> list[str]:
    out = ["| histogram | count | p50 | p99 | p99.9 | p99.99 | max |",
           "|---|---|---|---|---|---|---|"]
    for key, what, scale in (("lateness_ns", "lateness (corrected), us", 1),
                             ("lateness_raw_ns", "lateness (as logged), us", 1),
                             ("exec_ns", "DSP compute, us", 1),
                             ("pc_compute_ns", "PC model compute, us", 1),
                             ("model_age_ticks", "model age, ticks", 0)):
        q = timing.get(key) or {}
        cells = [(_us(q.get(k)) if scale else _num(q.get(k), "{:g}"))
                 for k in ("p50", "p99", "p99.9", "p99.99", "max")]
        out.append(f"| {what} | {q.get('count', 0):,} | " + " | ".join(cells) + " |")
    return out


def _pauses(t: dict) -> str:
    """The DSP's host pauses (docs/servo.md), as a sentence after the timing's first line."""
    p = (t.get("dsp") or {}).get("host_pauses") or {}
    if not p.get("measured"):
        return ""
    return (" Host pauses: "
            + describe_pauses(p.get("count", 0), p.get("paused_ns", 0), p.get("longest_ns", 0))
            + ".")


def markdown(summary: dict) -> str:
    """report.md's text from soak.json's dict."""
    s, t, f, v = summary["soak"], summary["timing"], summary["floor"], summary["versus_floor"]
    reps, tr, res, pc = (summary["repetitions"], summary["tracking"], summary["resources"],
                         summary["pc"])
    lines = [f"# Soak: {s['trajectory']}, {s['plant']} plant, {s['wall_s'] / 60:.1f} min",
             "", f"Started {s['started_utc']}; outcome: {s['outcome']} (exit {s['exit_code']});"
             f" log: {s['log']}; {summary['machine']['cpus']} CPUs, load average at the end "
             + ", ".join(f"{x:.2f}" for x in summary["machine"]["loadavg_end"]) + ".", "",
             f"Design: {s['design']}.", "",
             "## Repetitions", "",
             f"{reps['count']} repetitions, {reps['complete']} complete; held or faulted: "
             f"{len(reps['held_or_faulted'])}."]
    for h in reps["held_or_faulted"]:
        lines.append(f"- repetition {h['index']}: {h['outcome']}")
    for between in reps.get("faults_between", ()):
        lines.append(f"- the DSP was found in FAULT after the {between['after']} "
                     f"({between['at_s']:.0f} s): cleared with STOP")
    lines += ["", "## Timing of the DSP loop", "",
              f"{t['ticks']:,} ticks logged; {t['missed_deadlines']:,} deadlines missed; "
              f"{t['stalls_over_1ms']:,} stalls >= 1 ms, {t['stalls_over_10ms']:,} >= 10 ms; "
              f"FIFO minimum fill {t['fifo_level_min']}.{_pauses(t)}", "", *_quantile_rows(t), "",
              "![timing](soak_timing.png)", "", "## Beside the machine's floor", ""]
    if f.get("note"):
        lines += [f"Note: {f['note']}.", ""]
    lines.append(f"Floor: {f['tool']}, {f['blocks']} blocks, {f['seconds']:.0f} s, "
                 f"{f['ticks']:,} wake-ups: {f['missed_deadlines']:,} deadlines missed, "
                 f"{f['stalls_over_1ms']:,} stalls >= 1 ms, worst {f['max_ns'] / 1e6:.2f} ms.")
    if "stall_rate_ratio" in v:
        r = v["stall_rate_ratio"]
        m = v["missed_per_1000_ticks"]
        own, host = v["outside_host_gaps"], v["host_gaps"]
        hr, hm, iv = host["rate_ratio"], host["per_minute"], own["interval_95"]
        lines += ["", f"Missed deadlines per 1000 ticks: servo {m['servo']:.3f}, floor "
                  f"{m['floor']:.3f} (ratio {_num(v['missed_ratio'], '{:.2f}')})."
                  f" Outside the host's gaps (wake-ups >= {host['gap_ns'] / 1e6:g} ms late, "
                  f"both sides): servo {own['missed_per_1000_ticks']['servo']:.3f}, floor "
                  f"{own['missed_per_1000_ticks']['floor']:.3f}, ratio "
                  f"{_num(own['missed_ratio'], '{:.2f}')} (95 % interval "
                  f"{_num(iv['low'], '{:.2f}')} .. {_num(iv['high'], '{:.2f}')} were each "
                  f"deadline independent; wider in truth), target <= "
                  f"{v['missed_ratio_target']:g}: {'met' if v['missed_target_met'] else 'NOT met'}."
                  f" The host's gaps per minute: servo {hm['servo']:.2f}, floor "
                  f"{hm['floor']:.2f}; rate ratio {_num(hr['ratio'], '{:.2f}')} (95 % interval "
                  f"{_num(hr['low'], '{:.2f}')} .. {_num(hr['high'], '{:.2f}')}); of the "
                  f"servo's, {t['host_gaps']['with_steal']} of {t['host_gaps']['count']} with "
                  "steal the DSP measured."]
        lines[-1] += (f" Stalls per minute: servo {v['stalls_per_minute']['servo']:.2f}, "
                      f"floor {v['stalls_per_minute']['floor']:.2f}; rate ratio "
                      f"{_num(r['ratio'], '{:.2f}')} (95 % interval {_num(r['low'], '{:.2f}')}"
                      f" .. {_num(r['high'], '{:.2f}')}).")
        lines += ["", f"Whose: {v['whose']}."]
    ev = t.get("events") or {}
    lines += ["", "## Stalls > 1 ms", "",
              f"{ev.get('count', 0)} events ({ev.get('dropped', 0)} beyond the cap, counted "
              f"only); cost: worst tracking error in the {ev.get('cost_window_s', 0):g} s after"
              " minus before; host pause: the part the VM's host stole from the DSP's CPU, "
              "during which the emulated machine paused with it ([hal] pause_on_steal).", "",
              "| t (s) | repetition | state | stall (ms) | host pause (ms) | missed | cost (um) |",
              "|---|---|---|---|---|---|---|"]
    worst = sorted(ev.get("list", []), key=lambda e: -e["stall_ms"])[:30]
    for e in sorted(worst, key=lambda e: e["t_s"]):
        lines.append(f"| {e['t_s']:.1f} | {e['repetition']} | {e['state']} | "
                     f"{e['stall_ms']:.2f} | {e.get('host_pause_ms', 0):.0f} | {e['missed']} | "
                     f"{_num(e['cost_um'], '{:.1f}')} |")
    if len(ev.get("list", [])) > len(worst):
        lines.append(f"\n(the {len(worst)} longest shown; soak.json lists all kept)")
    lines += ["", "## Over time", "", "![intervals](soak_intervals.png)", "",
              "## The PC side", "",
              f"Telemetry: {pc['telemetry_read']:,} rows read, {pc['telemetry_lost']:,} lost. "
              f"PC model cycle p99 (worst repetition) {_us(pc['cycle_ns_p99_max'])} us, max "
              f"{_us(pc['cycle_ns_max'])} us. CPU share (psutil, over the soak): DSP "
              f"{_num(res['dsp']['cpu_share'], '{:.1%}')}, PC "
              f"{_num(res['pc']['cpu_share'], '{:.1%}')}.",
              "", "## Resources", "",
              "| process | RSS | rise of the lows after 1 min (MB) | slope (MB/h) | descriptors "
              "| sampled |",
              "|---|---|---|---|---|---|"]
    for who in ("dsp", "pc"):
        r, d = res[who]["rss"], res[who]["fds"]
        lines.append(f"| {who.upper()} | {r['verdict']} | {_num(r.get('rise_mb'), '{:.2f}')} "
                     f"| {_num(r.get('slope_mb_per_hour'), '{:.2f}')} | {d['verdict']} "
                     f"(lows {d.get('low_early', '-')} -> {d.get('low_late', '-')}, max "
                     f"{d.get('max', '-')}) | {res[who].get('sampled', 'interval ends')} |")
    heap = res["pc"].get("heap_in_use")
    if heap and "rise_mb" in heap:
        lines += ["", f"The PC's C heap in use (glibc malloc, at rest): {heap['verdict']}, "
                  f"rise {heap['rise_mb']:.2f} MB. An RSS that rises while this does not is "
                  "memory the allocator keeps for reuse, not a leak."]
    lines += ["", "![resources](soak_resources.png)", "", "## Tracking", "",
              f"Verdict: {tr['verdict']}"]
    if "first_rms_m" in tr:
        lines[-1] += (f" (first {tr['first_rms_m'] * 1e6:.1f} um RMS, last "
                      f"{tr['last_rms_m'] * 1e6:.1f} um: {tr['change_pct']:+.2f} %, limit "
                      f"{tr['limit_pct']:g} %).")
    lines += ["", "![tracking](soak_tracking.png)", ""]
    return "\n".join(lines)


def write_markdown(folder: Path, summary: dict, aggregate, floor_row=None) -> list[str]:
    """report.md and (with an aggregate) the figures; the file names written.
    ``floor_row``: the floor's merged histogram (beside the servo's; None: none)."""
    folder = Path(folder)
    names = [REPORT_FILE]
    (folder / REPORT_FILE).write_text(markdown(summary), encoding="utf-8")
    if aggregate is None:
        return names
    reps = summary["repetitions"]["list"]
    figs = (_timing_figure(aggregate, floor_row), _intervals_figure(summary["series"]),
            _resources_figure(summary["series"], reps), _tracking_figure(reps))
    for name, fig in zip(FIGURES, figs):
        fig.savefig(folder / name, dpi=_DPI)
        names.append(name)
    return names
