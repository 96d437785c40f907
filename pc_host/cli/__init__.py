"""The ``spm`` command line: one subcommand module each, wired here.

Exit codes: 0 done; 1 the job ran and found a violation or failure (named on stderr);
2 bad input (configuration, trajectory file, arguments), one message per problem.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence

from pc_host.cli._common import config_parent
from shared.errors import SpmError
from shared.version import software_version

# Each module has add_parser(subparsers, parents) and sets ``run`` on its parser(s).
_COMMANDS = (
    "pc_host.cli._run_cmd",
    "pc_host.cli._config_cmd",
    "pc_host.cli._kinematics_cmd",
    "pc_host.cli._check_cmd",
    "pc_host.cli._dynamics_cmd",
    "pc_host.cli._dsp_cmd",
    "pc_host.cli._pc_cmd",
    "pc_host.cli._monitor_cmd",
    "pc_host.cli._soak_cmd",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="spm", description="Stewart-platform PC/DSP controller emulator")
    parser.add_argument("--version", action="version",
                        version=f"spm {software_version('(not installed)')}")
    subparsers = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    parents = [config_parent()]
    for name in _COMMANDS:
        importlib.import_module(name).add_parser(subparsers, parents)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.run(args))
    except SpmError as exc:
        print(f"spm {args.command}: {exc}", file=sys.stderr)
        return 2 if isinstance(exc, ValueError) else 1
    except BrokenPipeError:
        # The reader went away (spm ik paper | head): not an error of ours. Point stdout at
        # devnull so that the interpreter's final flush does not raise again.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as exc:
        print(f"spm {args.command}: {exc.filename or ''}: {exc.strerror}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
