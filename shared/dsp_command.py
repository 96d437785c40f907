"""The DSP process's command line (``python -m dsp_node``): its options and the argv that
starts it, written once for dsp_node's own parser, ``spm dsp`` and the launchers (``spm run``,
the benchmarks), which may not import dsp_node.
"""

from __future__ import annotations

import argparse
import sys

from shared import realtime
from shared.config import Spec
from shared.options import DURATION_MAX_S, NumberOption
from shared.realtime import RealtimeOptions

MODULE = "dsp_node"
FLOOR_S = 1.0          # the floor measured before "ready" by default, s
FLOOR_MAX_S = 600.0    # longer tells nothing more of the machine and delays "ready"

# ``--duration`` as every command names it (``--duration-s``, its old name, still works).
DURATION = NumberOption("--duration", Spec(
    "s", "stop by itself after S seconds (benchmarks, tests; default: at SIGINT/SIGTERM)",
    gt=0, le=DURATION_MAX_S), "S", aliases=("--duration-s",))
FLOOR = NumberOption("--floor-s", Spec(
    "s", "measure the machine's floor (a bare paced loop) for S s before ready and print it "
    f"beside the timing summary (default {FLOOR_S:g}; 0: not measured)",
    ge=0, le=FLOOR_MAX_S), "S")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The DSP's options but ``--config`` / ``--set``: the real-time settings
    (shared.realtime), ``--duration`` (dest ``duration_s``), ``--floor-s``,
    ``--timing-json``, ``--launcher-pid``; the numbers range-checked (shared.options)."""
    realtime.add_arguments(parser)
    DURATION.add_to(parser, dest="duration_s")
    FLOOR.add_to(parser, default=FLOOR_S)
    parser.add_argument("--timing-json", metavar="PATH", default=None,
                        help="write the timing summary (loop and floor) to PATH as JSON at "
                             "the end")
    parser.add_argument("--launcher-pid", type=_pid, default=None, metavar="PID",
                        help="the launcher's PID (spm run): the DSP stops by itself, exit 1, "
                             "as soon as that process is no longer its parent (shared.lifeline)")


def _pid(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value <= 0:
        raise argparse.ArgumentTypeError(f"found {text!r}, expected a process ID > 0")
    return value


def command(config_file=None, overrides=(), options: RealtimeOptions | None = None,
            duration_s: float | None = None, floor_s: float | None = None,
            timing_json=None, launcher_pid: int | None = None) -> list[str]:
    """The argv that starts the DSP process with these options (None: its default)."""
    argv = [sys.executable, "-m", MODULE,
            *realtime.argv_of(options if options is not None else RealtimeOptions())]
    if config_file is not None:
        argv += ["--config", str(config_file)]
    for item in overrides:
        argv += ["--set", item]
    if duration_s is not None:
        argv += [DURATION.flag, repr(duration_s)]
    if floor_s is not None:
        argv += ["--floor-s", repr(floor_s)]
    if timing_json is not None:
        argv += ["--timing-json", str(timing_json)]
    if launcher_pid is not None:
        argv += ["--launcher-pid", str(int(launcher_pid))]
    return argv


def command_of(args: argparse.Namespace) -> list[str]:
    """The argv for options parsed by a parser with ``--config``, ``--set`` (dest
    ``overrides``) and :func:`add_arguments`: hands every one on."""
    return command(args.config, args.overrides, realtime.options_of(args), args.duration_s,
                   args.floor_s, args.timing_json, args.launcher_pid)
