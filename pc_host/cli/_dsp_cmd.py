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
from pc_host.run import _warm
from shared import dsp_command


def add_parser(subparsers, parents) -> None:
    p = subparsers.add_parser(
        "dsp", parents=parents,
        help="run the DSP servo process (creates the dual-port RAM; SIGINT stops it)")
    dsp_command.add_arguments(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    config_from_args(args)                 # ConfigError here: exit 2 with the problems
    _warm.wait()                           # the DSP's kernels, compiling beside the PC's
    sys.stdout.flush()
    sys.stderr.flush()
    argv = dsp_command.command_of(args)
    os.execv(argv[0], argv)                # returns only by raising OSError
    return 1
