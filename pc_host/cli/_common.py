"""What every subcommand shares: --config/--set, CSV output, and error reporting."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TextIO

import numpy as np

from shared.config import Config, load_config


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


def leg_names(prefix: str) -> list[str]:
    """['l1', ..., 'l6'] style column names for the six legs."""
    return [f"{prefix}{i}" for i in range(1, 7)]


POSE_NAMES = ("x", "y", "z", "alpha", "beta", "gamma")
