"""What every subcommand shares: --config/--set, CSV output, and error reporting."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TextIO

import numpy as np

from pc_host.trajectory import TrajectorySample, load_trajectory, sample_uniform
from shared.config import Config, load_config
from shared.kinematics import Kinematics
from shared.names import POSE_AXES as POSE_NAMES  # noqa: F401  (the subcommands' column names)
from shared.names import leg_names  # noqa: F401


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


def write_csv(path: str | Path, header: Sequence[str], columns: Sequence[np.ndarray],
              formats: Sequence[str] | None = None) -> None:
    """Write equal-length columns under ``header`` to ``path`` ('-' for standard output).

    Floats are written with 17 significant digits so that files round-trip exactly.
    """
    n = len(columns[0])
    if formats is None:
        formats = ["%.17g"] * len(columns)
    if str(path) == "-":
        _write_rows(sys.stdout, header, columns, formats, n)
        return
    with open(path, "w", newline="") as f:
        _write_rows(f, header, columns, formats, n)


def _write_rows(f: TextIO, header, columns, formats, n: int) -> None:
    f.write(",".join(header) + "\n")
    for i in range(n):
        f.write(",".join(fmt % col[i] for fmt, col in zip(formats, columns)) + "\n")


def add_trajectory_arguments(parser: argparse.ArgumentParser, output: bool) -> None:
    """TRAJ, --rate-hz and (if ``output``) -o/--output, as every trajectory command takes them."""
    parser.add_argument("trajectory", metavar="TRAJ",
                        help="paper | paper-smooth | FILE.csv | ptp:x=20mm,T=2 ...")
    if output:
        parser.add_argument("-o", "--output", default="-",
                            help="output CSV (default: standard output)")
    parser.add_argument("--rate-hz", type=float, default=1000.0,
                        help="sample rate (default 1000)")


def sampled_legs(args: argparse.Namespace) -> tuple[Config, TrajectorySample, np.ndarray,
                                                    np.ndarray, np.ndarray]:
    """(config, trajectory sample, l, l_dot, l_ddot) of the command's TRAJ at --rate-hz."""
    config = config_from_args(args)
    sample = sample_uniform(load_trajectory(args.trajectory), args.rate_hz)
    l, ld, ldd = Kinematics(config.geometry).leg_motion(sample.pose, sample.pose_rate,
                                                        sample.pose_acc)
    return config, sample, l, ld, ldd
