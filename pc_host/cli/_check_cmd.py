"""``spm check``: renders ``pc_host.feasibility.check_trajectory``'s report of a trajectory."""

from __future__ import annotations

import argparse

from rich.console import Console
from rich.table import Table

from pc_host.cli._common import add_trajectory_arguments, config_from_args
from pc_host.cli._console import stderr_console, stdout_console, styled
from pc_host.feasibility import check_trajectory
from pc_host.trajectory import load_trajectory, sample_uniform


def add_parser(subparsers, parents) -> None:
    p = subparsers.add_parser(
        "check", parents=parents, help="check a trajectory against the machine's limits",
        description="Leg lengths against the stroke, peak leg speed and acceleration against "
                    "the actuator's limits, worst Jacobian conditioning. Exit 1 on a violation.")
    add_trajectory_arguments(p, output=False)
    p.set_defaults(run=run)


def run(args: argparse.Namespace, console: Console | None = None,
        errors: Console | None = None) -> int:
    """The table and notes on ``console`` (stdout), each violation on ``errors`` (stderr)."""
    console = console or stdout_console()
    errors = errors or stderr_console()
    config = config_from_args(args)
    traj = load_trajectory(args.trajectory)
    sample = sample_uniform(traj, args.rate_hz)
    report = check_trajectory(config, sample)
    table = Table(title=f"{traj.name}: {len(sample)} samples at {args.rate_hz:g} Hz over "
                        f"{traj.duration_s:g} s")
    for column in ("quantity", "worst", "at t [s]", "leg", "limit", ""):
        table.add_column(column, justify="left" if column == "quantity" else "right")
    for f in report.findings:
        table.add_row(f.quantity, f"{f.value:.6g} {f.unit}", f"{f.t_s:.4f}",
                      str(f.leg or "-"), f"{f.limit:.6g} {f.unit}",
                      styled("VIOLATED", "red") if f.violated else styled("ok", "green"))
    console.print(table)
    for note in report.notes:
        console.print(f"note: {note}")
    for f in report.violations:
        errors.print(styled("violation: ", "red") + f.describe())
    if report.feasible:
        console.print("feasible: every leg within stroke, speed, acceleration and "
                      "conditioning limits")
    return 0 if report.feasible else 1
