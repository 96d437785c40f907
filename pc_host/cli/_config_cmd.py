"""``spm config show``: the resolved machine and settings, as TOML that loads back."""

from __future__ import annotations

import argparse
import sys

from pc_host.cli._common import config_from_args
from shared.config import config_to_toml


def add_parser(subparsers, parents) -> None:
    p = subparsers.add_parser("config", help="show the resolved configuration")
    sub = p.add_subparsers(dest="config_command", required=True, metavar="ACTION")
    show = sub.add_parser("show", parents=parents,
                          help="print the resolved configuration (defaults <- file <- --set)")
    show.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    config = config_from_args(args)
    sys.stdout.write(config_to_toml(config))
    return 0
