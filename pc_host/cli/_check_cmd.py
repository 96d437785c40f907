"""``spm check``: is a trajectory feasible on this machine? (kinematic limits only)."""

from __future__ import annotations

import argparse
from dataclasses import dataclass

import numpy as np
from rich.console import Console
from rich.table import Table

from pc_host.cli._common import add_trajectory_arguments, config_from_args
from pc_host.trajectory import load_trajectory, sample_uniform
from shared.config import Config
from shared.geometry import condition_number, jacobian
from shared.kinematics import Kinematics

# A jump between samples this much larger than the trajectory's own rate explains is a step
# in the commanded position (the paper's eq. 10 has two); reported, not a violation.
_STEP_TOLERANCE_M = 1e-4


@dataclass(frozen=True)
class Finding:
    """The worst value of one quantity along the trajectory."""

    quantity: str
    value: float
    t_s: float
    leg: int | None  # 1-based, None for whole-machine quantities
    limit: float
    unit: str
    violated: bool

    def describe(self) -> str:
        where = f"leg {self.leg}" if self.leg else "the platform"
        return (f"{self.quantity} of {where} is {self.value:.6g} {self.unit} at "
                f"t = {self.t_s:.4f} s, limit {self.limit:.6g} {self.unit}")


def add_parser(subparsers, parents) -> None:
    p = subparsers.add_parser(
        "check", parents=parents, help="check a trajectory against the machine's limits",
        description="Leg lengths against the stroke, peak leg speed and acceleration against "
                    "the actuator's limits, worst Jacobian conditioning. Exit 1 on a violation.")
    add_trajectory_arguments(p, output=False)
    p.set_defaults(run=run)


def check(config: Config, t_s: np.ndarray, pose, rate, acc) -> tuple[list[Finding], list[str]]:
    """Findings (worst stroke, speed, acceleration, conditioning) and notes on position steps."""
    kin = Kinematics(config.geometry)
    l, ld, ldd = kin.leg_motion(pose, rate, acc)
    lo, hi = config.geometry.leg_length_min_m, config.geometry.leg_length_max_m
    act = config.actuator
    findings = [
        _worst("shortest leg", -l, t_s, -lo, "m", sign=-1.0),
        _worst("longest leg", l, t_s, hi, "m"),
        _worst("peak leg speed", np.abs(ld), t_s, act.speed_max_mps, "m/s"),
        _worst("peak leg acceleration", np.abs(ldd), t_s, act.acceleration_max_mps2, "m/s^2"),
    ]
    cond = condition_number(jacobian(config.geometry, pose))
    k = int(np.argmax(cond))
    limit = config.kinematics.fk_condition_limit
    findings.append(Finding("worst Jacobian condition (1-norm)", float(cond[k]), float(t_s[k]),
                            None, limit, "", not cond[k] <= limit))
    notes = []
    if t_s.size > 1:
        dt = np.diff(t_s)[:, None]
        jump = np.abs(np.diff(l, axis=0) - dt * (ld[1:] + ld[:-1]) / 2.0)
        for k in np.flatnonzero(jump.max(axis=1) > _STEP_TOLERANCE_M):
            leg = int(np.argmax(jump[k]))
            notes.append(f"position step between t = {t_s[k]:.4f} and {t_s[k + 1]:.4f} s: "
                         f"leg {leg + 1} jumps {np.diff(l, axis=0)[k, leg] * 1e3:+.3f} mm "
                         "(the servo sees it as a step input)")
    return findings, notes


def _worst(quantity, values, t_s, limit, unit, sign=1.0) -> Finding:
    """The largest of ``values`` (N, 6), or the first NaN (np.argmax stops at NaN)."""
    k, leg = np.unravel_index(int(np.argmax(values)), values.shape)
    value = float(values[k, leg])
    # NaN compares false with everything: "not <=" makes a non-finite value a violation.
    return Finding(quantity, sign * value, float(t_s[k]), int(leg) + 1, sign * limit, unit,
                   not value <= limit)


def run(args: argparse.Namespace, console: Console | None = None) -> int:
    console = console or Console()
    config = config_from_args(args)
    traj = load_trajectory(args.trajectory)
    sample = sample_uniform(traj, args.rate_hz)
    findings, notes = check(config, sample.t_s, sample.pose, sample.pose_rate, sample.pose_acc)
    table = Table(title=f"{traj.name}: {len(sample)} samples at {args.rate_hz:g} Hz over "
                        f"{traj.duration_s:g} s")
    for column in ("quantity", "worst", "at t [s]", "leg", "limit", ""):
        table.add_column(column, justify="left" if column == "quantity" else "right")
    for f in findings:
        table.add_row(f.quantity, f"{f.value:.6g} {f.unit}", f"{f.t_s:.4f}",
                      str(f.leg or "-"), f"{f.limit:.6g} {f.unit}",
                      "[red]VIOLATED[/]" if f.violated else "[green]ok[/]")
    console.print(table)
    for note in notes:
        console.print(f"note: {note}")
    violations = [f for f in findings if f.violated]
    for f in violations:
        console.print(f"[red]violation:[/] {f.describe()}")
    if not violations:
        console.print("feasible: every leg within stroke, speed, acceleration and "
                      "conditioning limits")
    return 1 if violations else 0
