"""``spm check``: renders ``pc_host.feasibility.check_trajectory``'s report of a trajectory."""

from __future__ import annotations

import argparse

from rich.console import Console
from rich.table import Table

from pc_host.cli._common import add_trajectory_arguments, config_from_args
from pc_host.cli._console import ProgressBar, stderr_console, stdout_console, styled
from pc_host.feasibility import check_trajectory, format_time
from pc_host.trajectory import load_trajectory

# Work shorter than this (about a second) is done before a bar would be read.
PROGRESS_MIN_SAMPLES = 500_000


def add_parser(subparsers, parents) -> None:
    p = subparsers.add_parser(
        "check", parents=parents, help="check a trajectory against the machine's limits",
        description="Leg lengths against the stroke; leg speed and acceleration against the "
                    "actuator's limits; the Jacobian's conditioning against the FK's limit; the "
                    "nominal model's forces, peak against the peak force and RMS over the run "
                    "against the rated force. Every setpoint the DSP would receive is seen "
                    "(see --rate-hz). Violations go to stderr, one line each; exit 1 on a "
                    "violation, 2 on bad input.")
    add_trajectory_arguments(p, output=False)
    p.set_defaults(run=run)


def run(args: argparse.Namespace, console: Console | None = None,
        errors: Console | None = None) -> int:
    """The table and notes on ``console`` (stdout), each violation on ``errors`` (stderr)."""
    console = console or stdout_console()
    errors = errors or stderr_console()
    config = config_from_args(args)
    traj = load_trajectory(args.trajectory)
    with ProgressBar(errors, "checking", PROGRESS_MIN_SAMPLES) as bar:
        report = check_trajectory(config, traj, args.rate_hz, progress=bar)
    extra = (f" and {report.feature_samples} feature instants" if report.feature_samples
             else "")
    table = Table(title=f"{traj.name}: {report.samples} samples at {report.rate_hz:g} Hz"
                        f"{extra} over {traj.duration_s:g} s")
    for column in ("quantity", "worst", "at t [s]", "leg", "limit", ""):
        table.add_column(column, justify="left" if column == "quantity" else "right")
    for f in report.findings:
        table.add_row(f.quantity, f"{f.value:.6g} {f.unit}",
                      "run" if f.t_s is None else format_time(f.t_s),
                      str(f.leg or "-"), f"{f.limit:.6g} {f.unit}",
                      styled("VIOLATED", "red") if f.violated else styled("ok", "green"))
    console.print(table)
    for note in report.notes:
        console.print(f"note: {note}")
    for f in report.violations:
        errors.print(styled("violation: ", "red") + f.describe())
    if report.feasible:
        console.print("feasible: within stroke, speed, acceleration, force and conditioning "
                      "limits")
    return 0 if report.feasible else 1
