"""``spm dsp``: the DSP servo process alone, launched by module name (``python -m dsp_node``).

pc_host never imports dsp_node or hal (tests/test_imports.py holds it): this command checks
the configuration here, so that a bad file is reported like every other command's, then
replaces itself with the DSP process (``os.execv``), which owns the dual-port RAM, the
board and the 1 ms loop until SIGINT/SIGTERM (docs/servo.md).
"""

from __future__ import annotations

import argparse
import os
import sys

from pc_host.cli._common import config_from_args
from pc_host.run._dsp_process import MODULE
from shared import realtime


def add_parser(subparsers, parents) -> None:
    p = subparsers.add_parser(
        "dsp", parents=parents,
        help="run the DSP servo process (creates the dual-port RAM; SIGINT stops it)")
    realtime.add_arguments(p)
    p.add_argument("--duration-s", type=float, default=None, metavar="S",
                   help="stop by itself after S seconds (benchmarks)")
    p.add_argument("--floor-s", type=float, default=1.0, metavar="S",
                   help="measure the machine's floor (a bare paced loop) for S s before ready "
                        "and print it beside the timing summary (default 1; 0: not measured)")
    p.add_argument("--timing-json", metavar="PATH", default=None,
                   help="write the timing summary (loop and floor) to PATH as JSON at the end")
    p.set_defaults(run=run)


def dsp_argv(args: argparse.Namespace) -> list[str]:
    """The DSP process's command line for these arguments."""
    argv = [sys.executable, "-m", MODULE, *realtime.argv_of(realtime.options_of(args))]
    if args.config is not None:
        argv += ["--config", str(args.config)]
    for item in args.overrides:
        argv += ["--set", item]
    if args.duration_s is not None:
        argv += ["--duration-s", repr(args.duration_s)]
    argv += ["--floor-s", repr(args.floor_s)]
    if args.timing_json is not None:
        argv += ["--timing-json", args.timing_json]
    return argv


def run(args: argparse.Namespace) -> int:
    config_from_args(args)                 # ConfigError here: exit 2 with the problems
    sys.stdout.flush()
    sys.stderr.flush()
    argv = dsp_argv(args)
    os.execv(argv[0], argv)                # returns only by raising OSError
    return 1
