"""The ``spm`` command line: one subcommand module each, wired here.

Exit codes: 0 done; 1 the job ran and found a violation or failure (named on stderr), or
the machine failed it (a full disk, an I/O error: ``MACHINE_ERRNOS``, the file named);
2 bad input (configuration, trajectory file, arguments, a path that cannot be read or
written), one message per problem; 130 stopped by SIGINT, SIGTERM or SIGHUP
(pc_host.cli._signals, installed here before the commands' modules load: they compile
kernels on a new checkout).
"""

from __future__ import annotations

import argparse
import errno
import importlib
import os
import sys
from collections.abc import Sequence

from pc_host.cli import _signals
from pc_host.run import _warm

# OSErrors that are the machine's, not the input's: the job failed (exit 1), not bad input.
MACHINE_ERRNOS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EIO, errno.EFBIG,
                            errno.ENOMEM})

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
    "pc_host.cli._warmup_cmd",
)


def build_parser() -> argparse.ArgumentParser:
    from pc_host.cli._common import config_parent
    from shared.version import software_version

    parser = argparse.ArgumentParser(
        prog="spm", description="Stewart-platform PC/DSP controller emulator")
    parser.add_argument("--version", action="version",
                        version=f"spm {software_version('(not installed)')}")
    subparsers = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    parents = [config_parent()]
    for name in _COMMANDS:
        importlib.import_module(name).add_parser(subparsers, parents)
    parser.set_defaults(command_names=tuple(subparsers.choices))
    return parser


def _command_word(argv: Sequence[str]) -> str | None:
    """The subcommand as typed, before the arguments are parsed (the first word)."""
    return next((a for a in argv if not a.startswith("-")), None)


class _CompileNotice:
    """"compiling kernels" on stderr at the first numba compile of a command (a new checkout,
    an edited kernel source), naming the command. One numba listener a process, armed by
    ``main`` for its own call only: a program or a test that calls ``main`` many times in one
    process registers nothing more, and a compile outside ``main`` says nothing."""

    command: str | None = None      # the running main's "spm <command>"; None: not armed
    said = False
    registered = False
    quiet = False                   # the test suite's in-process calls compare stderr

    @classmethod
    def arm(cls, command: str) -> None:
        cls.command, cls.said = command, False
        if not cls.registered:
            from shared.numba_cache import on_every_compile

            on_every_compile(cls._compiling)
            cls.registered = True

    @classmethod
    def disarm(cls) -> None:
        cls.command = None

    @classmethod
    def _compiling(cls) -> None:
        if cls.command is not None and not cls.said and not cls.quiet:
            cls.said = True
            print(f"{cls.command}: compiling kernels (once per checkout, about 25 s on two "
                  "idle cores; spm warm-up does it ahead)", file=sys.stderr, flush=True)


def _misplaced(argv: Sequence[str], commands: Sequence[str]) -> str | None:
    """What to say when a command's option comes before the command (``spm --config X
    check``), where argparse would call the option's value an invalid command."""
    if not argv or not argv[0].startswith("-") or argv[0] in ("-h", "--help", "--version"):
        return None
    command = next((i for i, word in enumerate(argv) if word in commands), None)
    if command is None:
        return None
    fixed = [argv[command], *argv[:command], *argv[command + 1:]]
    return (f"spm: {argv[0].split('=')[0]}: found before the command {argv[command]!r}, "
            f"expected after it (every option belongs to a command): spm {' '.join(fixed)}")


def main(argv: Sequence[str] | None = None) -> int:
    # The process's own command line (the console script): the handlers stay to the end, so
    # that a signal during the interpreter's shutdown (seconds of garbage collection after
    # numba's compiles) is acknowledged, not a death by SIGINT (-2 instead of the code). In
    # process (a test's ``main([...])``) they are given back.
    own_process = argv is None
    argv = list(sys.argv[1:] if argv is None else argv)
    word = _command_word(argv)
    previous: dict = {}
    try:
        try:
            previous = _signals.install(f"spm {word}" if word else "spm")
            _CompileNotice.arm(f"spm {word}" if word else "spm")
            _signals.track_compiles(_warm.kill)
            _warm.start(word)              # the DSP's kernels compile beside the PC's
            try:
                _warm.load_pc(word)        # ... which the command will call: loaded now
            except KeyboardInterrupt:
                # Nothing of the command exists yet: end now, as a compile ended by the
                # signal thread does, not through the interpreter's finalization (its
                # garbage collection after numba's compile took 1-1.5 s, loaded machine).
                _warm.kill()
                sys.stdout.flush()
                sys.stderr.flush()
                os._exit(_signals.EXIT_INTERRUPTED)
            code = _main(argv)
        except KeyboardInterrupt:    # a stop signal (or Ctrl-C) outside a controlled stop
            code = _signals.EXIT_INTERRUPTED
        except SystemExit as exc:    # argparse: --help (0), bad arguments (2)
            code = exc.code if isinstance(exc.code, int) else 2
        return _signals.EXIT_INTERRUPTED if _signals.received() is not None else code
    finally:
        _CompileNotice.disarm()
        _warm.end()
        if own_process:
            _signals.finished()
        else:
            _signals.restore(previous)


def _main(argv: list[str]) -> int:
    from shared.errors import SpmError

    parser = build_parser()
    misplaced = _misplaced(argv, parser.get_default("command_names"))
    if misplaced:
        print(misplaced, file=sys.stderr)
        return 2
    args = parser.parse_args(argv)
    _signals.name_command(f"spm {args.command}")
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
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"spm {args.command}: {where}{exc.strerror or exc}", file=sys.stderr)
        return 1 if exc.errno in MACHINE_ERRNOS else 2


if __name__ == "__main__":
    sys.exit(main())
