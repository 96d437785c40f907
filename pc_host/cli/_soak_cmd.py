"""``spm soak``: both processes for minutes or hours, the trajectory repeated, the timing
against the machine's floor (pc_host.soak, docs/soak.md); ``spm soak --compare A B``."""

from __future__ import annotations

import argparse
import re
import time

from pc_host.cli._common import Signals, config_from_args, print_refusal
from pc_host.cli._console import stderr_console, stdout_console
from shared import realtime
from shared.config import Spec
from shared.options import DURATION_MAX_S, NumberOption

_UNITS = {"s": 1.0, "m": 60.0, "h": 3600.0}
_DURATION = re.compile(r"^\s*(\d+(?:\.\d*)?)\s*([smh]?)\s*$")
_PLAIN_S = 10.0          # a plain progress line this often when stdout is not a terminal
INTERVAL = NumberOption("--interval", Spec(
    "s", "the per-interval series' interval", gt=0, le=DURATION_MAX_S), "S")
FLOOR_SHARE = NumberOption("--floor-share", Spec(
    "", "the share of the soak's time the floor gets (dimensionless)", ge=0, le=0.9), "F")


def duration(text: str) -> float:
    """``90``, ``90s``, ``10m``, ``8h`` -> seconds (an argparse type)."""
    m = _DURATION.match(text)
    if not m or float(m.group(1)) <= 0:
        raise argparse.ArgumentTypeError(f"found {text!r}, expected a duration > 0 such as "
                                         "90s, 10m or 8h")
    return float(m.group(1)) * _UNITS[m.group(2) or "s"]


def add_parser(subparsers, parents) -> None:
    from pc_host.soak import LOG_MODES

    p = subparsers.add_parser(
        "soak", parents=parents, help="both processes for minutes or hours, timing against "
                                      "the machine's floor",
        description="Starts the DSP process as spm run does and repeats the trajectory "
                    "(each repetition a spm pc-like run from rest) until the duration or "
                    "Ctrl-C, the machine's floor (cyclictest, else a bare loop) measured "
                    "between repetitions; writes the soak folder (soak.json, report.md and "
                    "figures, HdrHistogram logs). Exit 0 only if every repetition completed. "
                    "--compare A B: two soak folders side by side.")
    p.add_argument("--duration", type=duration, default=600.0, metavar="D",
                   help="how long: 90s, 10m, 8h (default 10m)")
    p.add_argument("--trajectory", default="paper-smooth", metavar="TRAJ",
                   help="paper | paper-smooth | FILE.csv | ptp:... (default paper-smooth)")
    p.add_argument("--plant", choices=("default", "nominal"), default="default",
                   help="nominal: the plant equal to the controller's model")
    p.add_argument("--out", metavar="DIR", default=None,
                   help="the soak folder (new or empty; default runs/<UTC time>-soak-<traj>)")
    p.add_argument("--log", choices=LOG_MODES, default="decimated",
                   help="full: every repetition's run folder; decimated (default): "
                        "per-interval aggregates and the worst stalls' rows; none: "
                        "aggregates only")
    INTERVAL.add_to(p, default=10.0)
    FLOOR_SHARE.add_to(p, default=0.2)
    p.add_argument("--no-telemetry", action="store_true", help="do not open zenoh")
    p.add_argument("--compare", nargs=2, metavar=("A", "B"), default=None,
                   help="compare two soak folders (nothing is run)")
    realtime.add_arguments(p, whose="of the DSP process (and the floor)")
    p.set_defaults(run=run)


class _Progress:
    """The soak's progress: a one-line bar on a terminal, plain lines otherwise."""

    def __init__(self, console):
        self.console = console
        self._live = None
        self._next_plain = 0.0

    @staticmethod
    def text(s: dict) -> str:
        return (f"soak {s['elapsed_s'] / 60:5.1f} / {s['duration_s'] / 60:.1f} min  "
                f"repetitions {s['repetitions']} (held {s['held']})  missed deadlines "
                f"{s['missed']}  stalls {s['stalls']}  worst lateness "
                f"{s['worst_lateness_ns'] / 1e6:.2f} ms  [{s['phase']}]")

    def __call__(self, s: dict) -> None:
        if self.console.is_terminal:
            from rich.progress import BarColumn, Progress, TextColumn

            if self._live is None:
                self._live = Progress(BarColumn(), TextColumn("{task.description}"),
                                      console=self.console, transient=True,
                                      auto_refresh=False)
                self._live.start()
                self._task = self._live.add_task("", total=s["duration_s"])
            self._live.update(self._task, completed=min(s["elapsed_s"], s["duration_s"]),
                              description=self.text(s), refresh=True)
        elif time.monotonic() >= self._next_plain:
            self._next_plain = time.monotonic() + _PLAIN_S
            self.console.print(self.text(s))

    def event(self, msg: str) -> None:
        if self._live is not None:
            self._live.console.print(msg)
        else:
            self.console.print(msg)

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        if self._live is not None:
            self._live.stop()


def run(args: argparse.Namespace) -> int:
    out, err = stdout_console(), stderr_console()
    if args.compare:
        from pc_host.soak._compare import compare, compare_markdown

        a, b = args.compare
        out.print(compare_markdown(a, b, compare(a, b)))
        return 0
    from pc_host.host import Infeasible
    from pc_host.run import run_folder
    from pc_host.soak import Soak, SoakSettings, default_cyclictest
    from pc_host.trajectory import load_trajectory
    from shared.config import nominal_plant

    config = config_from_args(args)
    if args.plant == "nominal":
        config = nominal_plant(config)
    traj = load_trajectory(args.trajectory)
    folder = run_folder(args.out, f"soak-{traj.name}")
    settings = SoakSettings(duration_s=args.duration, log=args.log, interval_s=args.interval,
                            floor_share=args.floor_share, cyclictest=default_cyclictest(),
                            plant=args.plant, telemetry=not args.no_telemetry)
    progress = _Progress(out)
    soak = Soak(config, traj, folder, settings, realtime=realtime.options_of(args),
                progress=progress, log=progress.event)
    try:
        with Signals(soak.request_stop), progress:
            summary = soak.run()
    except Infeasible as e:
        return print_refusal(err, e, "spm soak")
    _print(out, summary)
    out.print(f"soak folder: {folder}")
    if summary["soak"]["exit_code"] != 0:
        err.print(f"soak not clean: {summary['soak']['outcome']}; "
                  f"{len(summary['repetitions']['held_or_faulted'])} repetition(s) held or "
                  "faulted")
    return summary["soak"]["exit_code"]


def _print(out, s: dict) -> None:
    t, v, tr, res = s["timing"], s["versus_floor"], s["tracking"], s["resources"]
    lat, comp = t["lateness_ns"] or {}, t["exec_ns"] or {}

    def us(q, k):
        return "-" if not q or q.get(k) is None else f"{q[k] / 1e3:.1f}"
    out.print(f"{s['repetitions']['count']} repetitions ({s['repetitions']['complete']} "
              f"complete) in {s['soak']['wall_s'] / 60:.1f} min; {t['ticks']:,} ticks, "
              f"{t['missed_deadlines']} deadlines missed, {t['stalls_over_1ms']} stalls "
              ">= 1 ms")
    out.print(f"lateness (corrected) p50 {us(lat, 'p50')} p99 {us(lat, 'p99')} p99.9 "
              f"{us(lat, 'p99.9')} p99.99 {us(lat, 'p99.99')} max {us(lat, 'max')} us; "
              f"compute p50 {us(comp, 'p50')} p99 {us(comp, 'p99')} max {us(comp, 'max')} us")
    if "stall_rate_ratio" in v:
        r = v["stall_rate_ratio"]
        ratio = "-" if v["missed_ratio"] is None else f"{v['missed_ratio']:.2f}"
        own = v["outside_host_gaps"]["missed_ratio"]
        own = "-" if own is None else f"{own:.2f}"
        met = "met" if v["missed_target_met"] else "NOT met"
        out.print(f"floor ({s['floor']['tool']}): missed {s['floor']['missed_deadlines']} in "
                  f"{s['floor']['ticks']:,} wake-ups; missed-deadline ratio {ratio}, outside "
                  f"the host's gaps {own} (target <= {v['missed_ratio_target']:g}: {met})"
                  f"; stall rate ratio {r['ratio']:.2f} ({r['low']:.2f} .. {r['high']:.2f}); "
                  f"{v['whose']}")
    elif s["floor"].get("note"):
        out.print(s["floor"]["note"])
    out.print(f"memory: DSP {res['dsp']['rss']['verdict']}, PC {res['pc']['rss']['verdict']}; "
              f"descriptors: DSP {res['dsp']['fds']['verdict']}, PC {res['pc']['fds']['verdict']}"
              f"; tracking: {tr['verdict']}")
