"""``spm run`` (both processes, real time) and ``spm sim`` (lock-step, virtual time): the
paper's experiment end to end, into a run folder with its report and figures."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from pc_host.cli._common import (
    Signals,
    add_run_arguments,
    config_from_args,
    print_refusal,
    tracked_duration,
)
from pc_host.cli._console import ProgressBar, stderr_console, stdout_console
from pc_host.host import Infeasible
from pc_host.run import render_summary, run_folder
from pc_host.trajectory import load_trajectory
from shared import realtime
from shared.config import nominal_plant


def _common(p: argparse.ArgumentParser) -> None:
    add_run_arguments(p, "paper")
    p.add_argument("--plant", choices=("default", "nominal"), default="default",
                   help="nominal: the plant equal to the controller's model ([plant.*] "
                        "departures, friction, amplifier lag and disturbance off)")
    p.add_argument("--out", metavar="DIR", default=None,
                   help="the run folder (new or empty; default runs/<UTC time>-<trajectory>)")


def add_parser(subparsers, parents) -> None:
    p = subparsers.add_parser(
        "run", parents=parents, help="the experiment in real time: DSP and PC processes",
        description="Starts the DSP process (the 1 ms servo on the simulated board) and the "
                    "PC host, homes, arms, approaches the trajectory's start, tracks it, "
                    "brings the platform to rest and stops both; writes the run folder (log, "
                    "config, report.json, figures). Ctrl-C/SIGTERM: a controlled stop, then "
                    "the same clean-up. Exit 0 only for a run completed without a fault.")
    _common(p)
    p.add_argument("--no-telemetry", action="store_true", help="do not open zenoh")
    realtime.add_arguments(p, whose="of the DSP process")
    p.set_defaults(run=run_realtime)
    s = subparsers.add_parser(
        "sim", parents=parents, help="the same experiment in lock-step (virtual time)",
        description="The PC and DSP steps in one process on a virtual clock against the "
                    "simulated board: deterministic, faster than real time; the same run "
                    "folder, report and figures as spm run.")
    _common(s)
    s.set_defaults(run=run_lockstep)


def _prepare(args):
    config = config_from_args(args)
    if args.plant == "nominal":
        config = nominal_plant(config)
    traj = load_trajectory(args.trajectory)
    duration = tracked_duration(args, config, traj)     # before a run folder is made
    return config, traj, duration, run_folder(args.out, traj.name)


def run_realtime(args: argparse.Namespace) -> int:
    from pc_host.dashboard import DashboardState, LiveDashboard
    from pc_host.report import write_report
    from pc_host.run import DashboardSink, RealtimeRun

    out, err = stdout_console(), stderr_console()
    config, traj, duration, folder = _prepare(args)
    state = DashboardState(config)
    live = LiveDashboard(state, out)       # plain log lines when stdout is not a terminal
    session = RealtimeRun(config, traj, folder, plant=args.plant, step=args.step,
                          duration_s=duration, telemetry=not args.no_telemetry,
                          sink=DashboardSink(state, live), log=live.event,
                          write_report=write_report,
                          realtime=realtime.options_of(args))
    try:
        with Signals(session.request_stop), live:
            result = session.run()
    except Infeasible as e:
        return print_refusal(err, e, "spm run")
    return _finish(out, err, result, config)


def run_lockstep(args: argparse.Namespace) -> int:
    from pc_host.report import write_report
    from pc_host.run import LockstepRun

    out, err = stdout_console(), stderr_console()
    config, traj, duration, folder = _prepare(args)
    bar = ProgressBar(err, "lock-step")
    session = LockstepRun(config, traj, folder, plant=args.plant, step=args.step,
                          duration_s=duration, progress=bar)
    try:
        with Signals(session.request_stop):
            with bar:
                result = session.run()
            result.add_report(write_report)     # the bar gone first, as the run is
    except Infeasible as e:
        return print_refusal(err, e, "spm sim")
    return _finish(out, err, result, config)


def _finish(out, err, result, config) -> int:
    if result.folder is None:          # it never moved: nothing to report, no folder kept
        err.print(f"run not completed: {result.outcome}")
        return result.exit_code
    if result.report is not None:
        meta = _run_json(result.folder)
        whole = meta.get("duration_s") is None and not meta.get("step")
        out.print(render_summary(result.report, result, config, meta.get("faults", []), whole))
    elif result.no_report:
        err.print(result.no_report)
    else:
        err.print(f"the report could not be written: {result.report_error}")
    line = f"run folder: {result.folder}"
    out.print(line)
    if result.exit_code != 0:
        err.print(f"run not completed: {result.outcome}")
    return result.exit_code


def _run_json(folder: Path) -> dict:
    """The run's run.json (the DSP's latched faults at the end, what was tracked); {} if it
    cannot be read (the summary then says less, the folder has what there is)."""
    try:
        meta = json.loads((folder / "run.json").read_text())
    except (OSError, ValueError):
        return {}
    return meta if isinstance(meta, dict) else {}
