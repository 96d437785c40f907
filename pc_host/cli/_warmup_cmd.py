"""``spm warm-up``: every kernel compiled into numba's on-disk cache ahead of the first run.

Every entry point of the PC's kernels compiles in this process (the CLI's entry already
started the DSP's beside them: pc_host.run._warm); this waits for both, then checks that
every kernel source and entry point reads as cached. A new checkout's first ``spm run``
compiles what it calls by itself; this is for an install step or a CI image. Exit 0 when
all are cached, 1 if some are not (named).
"""

from __future__ import annotations

import argparse
import sys

from pc_host.run import _warm


def add_parser(subparsers, parents) -> None:
    p = subparsers.add_parser(
        "warm-up", help="compile every kernel ahead (once per checkout; about a minute)",
        description="Compiles the PC's kernels here and the DSP's in a parallel process, "
                    "into numba's on-disk cache, so that the first spm run starts in a few "
                    "seconds. Exit 0 when every kernel is cached, 1 if some are not.")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    import shared.dynamics
    from shared.numba_cache import is_cached

    shared.dynamics.warm_up()          # every entry point of the PC's (the kinematics' too)
    code = _warm.wait()
    missing = [rel for rel, functions in _warm.DSP_KERNELS + _warm.PC_KERNELS
               if not is_cached(rel, functions)]
    if missing:
        print(f"spm warm-up: not in numba's cache after the warm-up: {', '.join(missing)} "
              f"(the DSP's compile exited with code {code})", file=sys.stderr)
        return 1
    print("spm warm-up: every kernel is in numba's cache", file=sys.stderr)
    return 0
