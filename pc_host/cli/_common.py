"""What every subcommand shares: --config/--set, CSV output, signals and error reporting."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from pc_host.cli._signals import Signals  # noqa: F401  (re-exported for the commands)
from pc_host.trajectory import (
    CsvTrajectory,
    TrajectorySample,
    load_trajectory,
    sample_uniform,
)
from shared.config import Config, load_config
from shared.geometry import outside_stroke
from shared.kinematics import Kinematics
from shared.names import leg_label, leg_names  # noqa: F401


def config_parent() -> argparse.ArgumentParser:
    """Parent parser with the options that every command takes."""
    parent = argparse.ArgumentParser(add_help=False)
    group = parent.add_argument_group("configuration")
    group.add_argument("--config", metavar="FILE", type=Path,
                       help="TOML machine description laid over the built-in defaults")
    group.add_argument("--set", metavar="SECTION.KEY=VALUE", action="append", default=[],
                       dest="overrides",
                       help="override one key (TOML value), after --config; repeatable")
    return parent


def config_from_args(args: argparse.Namespace) -> Config:
    """The configuration the options ask for; raises ConfigError listing every problem."""
    return load_config(args.config, args.overrides)


def add_trajectory_arguments(parser: argparse.ArgumentParser, output: bool,
                             rate_default: float | None = 1000.0,
                             rate_help: str = "sample rate (default 1000)") -> None:
    """TRAJ, --rate-hz and (if ``output``) -o/--output, as every trajectory command takes them."""
    parser.add_argument("trajectory", metavar="TRAJ",
                        help="paper | paper-smooth | FILE.csv | ptp:x=20mm,T=2 ...")
    if output:
        parser.add_argument("-o", "--output", default="-",
                            help="output CSV (default: standard output)")
    parser.add_argument("--rate-hz", type=float, default=rate_default, help=rate_help)


def sampled_legs(args: argparse.Namespace) -> tuple[Config, TrajectorySample, np.ndarray,
                                                    np.ndarray, np.ndarray, list[str]]:
    """(config, trajectory sample, l, l_dot, l_ddot, the files read) of the command's TRAJ
    at --rate-hz."""
    config = config_from_args(args)
    traj = load_trajectory(args.trajectory)
    sample = sample_uniform(traj, args.rate_hz)
    l, ld, ldd = Kinematics(config.geometry).leg_motion(sample.pose, sample.pose_rate,
                                                        sample.pose_acc)
    files = [traj.source] if isinstance(traj, CsvTrajectory) else []
    return config, sample, l, ld, ldd, files


def stroke_warning(command: str, config: Config, t_s: np.ndarray, l: np.ndarray) -> str | None:
    """One line on the samples (t_s (N,) s, leg lengths l (N, 6) m) outside the stroke:
    how many, the first one's time, leg and length, and the stroke; None if there are none."""
    lo, hi = config.geometry.leg_length_min_m, config.geometry.leg_length_max_m
    outside = outside_stroke(l, lo, hi)
    if not outside.any():
        return None
    k, leg = np.argwhere(outside)[0]
    return (f"spm {command}: warning: {int(outside.any(axis=1).sum())} sample(s) outside the "
            f"stroke, first at t = {t_s[k]:.4f} s, leg {leg_label(int(leg))}: {l[k, leg]:.6f} m, "
            f"stroke {lo:g}..{hi:g} m (see spm check)")


def add_run_arguments(parser: argparse.ArgumentParser, default_trajectory: str) -> None:
    """--trajectory, --duration and --step, as every command that runs a trajectory on the
    machine (spm pc, spm run, spm sim) takes them."""
    parser.add_argument("--trajectory", default=default_trajectory, metavar="TRAJ",
                        help="paper | paper-smooth | FILE.csv | ptp:x=20mm,T=2 ... "
                             f"(default {default_trajectory}; approached from the present "
                             "pose)")
    parser.add_argument("--duration", type=float, default=None, metavar="S",
                        help="track only the first S seconds of the trajectory")
    parser.add_argument("--step", action="store_true",
                        help="no approach: feed the trajectory as printed from its time 0 "
                             "(paper: the 28 mm step at 0.2 s, a step test)")


def print_refusal(err, infeasible, command: str) -> int:
    """An infeasible trajectory's violations, one a line on ``err``, and that nothing moved;
    returns the exit code (1)."""
    from pc_host.cli._console import styled

    for f in infeasible.report.violations:
        err.print(styled("violation: ", "red") + f.describe())
    err.print(f"{command}: {infeasible.args[0].split(':')[0]}; nothing was moved")
    return 1

