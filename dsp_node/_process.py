"""The DSP process (``python -m dsp_node``, launched by ``spm dsp``): set-up, the loop, the end.

Start: the configuration; the dual-port RAM created as the DSP side (a stale segment is
recovered; a live one refused); the board opened in real time, configured (homed at the
reference pose) and activated; every kernel warmed up; the real-time settings that are
permitted (shared.realtime: SCHED_FIFO, CPU affinity, mlockall, a CPU wake-up latency
request if asked; one warning naming those that are not); the
garbage collector frozen and disabled; then "ready" on stderr and ticks in IDLE until a PC
arms it. End: on SIGINT/SIGTERM, or when orphaned (ServoLoop.orphaned), a controlled stop,
the board closed, the segment removed, the timing summary printed, exit 0; after a
PEER_CORRUPT segment or an INTERNAL error of the loop's (ServoLoop.serve's "peer_corrupt",
"internal"): the same controlled stop and clean-up, exit 1.
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import signal
import sys

from dsp_node._loop import ServoLoop
from dsp_node._servo import ServoCore
from shared import dsp_command, realtime
from shared.errors import SpmError
from shared.files import write_text_atomically
from shared.latency import Quantiles, measure_floor


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="spm dsp", description="the DSP servo process")
    p.add_argument("--config", metavar="FILE", help="TOML laid over the built-in defaults")
    p.add_argument("--set", metavar="SECTION.KEY=VALUE", action="append", default=[],
                   dest="overrides", help="override one key (TOML value); repeatable")
    dsp_command.add_arguments(p)
    return p


def warm_up(config, board) -> None:
    """Compile and run every kernel and every path of the tick once, before "ready"."""
    import numpy as np

    from dsp_node._kernels import warm
    from hal._kernels import warm as board_warm
    from shared.dynamics import warm_up as dyn_warm
    from shared.kinematics import warm_up as kin_warm
    from shared.records import SETPOINT

    kin_warm()
    dyn_warm()
    warm()
    board_warm()         # loaded when the board was built; run once here like the others
    scratch = ServoCore(config)
    fb = board.feedback.record.copy()
    sp = np.zeros((), SETPOINT)
    sp["l_d_m"] = fb["leg_length_m"]
    for i in range(20):
        scratch.step(fb, sp if i % 2 else None, None, 0, True, i * config.dsp.period_ns)


def write_timing_json(path: str, loop: ServoLoop, floor, rt: realtime.Applied) -> None:
    """The loop's timing, the floor and the real-time settings refused or held as JSON (for
    a launcher's run report); written beside and renamed, so a reader never sees half a
    file."""
    t = loop.timing
    doc = {"ticks": t.ticks, "overruns": t.overruns,
           "lateness_ns": Quantiles.of(t.lateness).as_dict(),
           "compute_ns": Quantiles.of(t.compute).as_dict(),
           "idle_watchdog_rearms": loop.core.supervisor.idle_rearms,
           "internal_errors": loop.internal_errors,
           "floor": None if floor is None else floor.as_dict(),
           "realtime": {"refused": rt.refused, "cpu_latency_us": rt.cpu_latency_us}}
    write_text_atomically(path, json.dumps(doc, indent=1) + "\n")


def main(argv=None) -> int:
    args = parser().parse_args(argv)
    stop = {"signal": None}

    def on_signal(signum, _frame):
        stop["signal"] = signum

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    try:
        return _run(args, stop)
    except SpmError as exc:
        print(f"spm dsp: {exc}", file=sys.stderr)
        return 2 if isinstance(exc, ValueError) else 1


def _run(args, stop) -> int:
    from hal import create_board
    from shared.clock import now_ns, seconds_to_ns
    from shared.config import load_config
    from shared.dpram import Dpram, Side

    config = load_config(args.config, args.overrides)
    dpram = Dpram.create(config.dpram, Side.DSP)
    board = None
    try:
        if dpram.segment.replaced:
            print(f"spm dsp: {dpram.segment.replaced}", file=sys.stderr)
        board = create_board(config, timing="realtime")
        board.configure(now_ns())
        warm_up(config, board)
        rt = realtime.apply(realtime.options_of(args))     # held until the process ends
        if rt.refused:
            print("spm dsp: warning: not permitted here: " + "; ".join(rt.refused),
                  file=sys.stderr)
        # The floor with the loop's own settings (scheduler, affinity, memory lock), just
        # before it (the board still inactive: no watchdog to feed): the machine's share of
        # every timing figure the loop will report.
        floor = measure_floor(args.floor_s, config.dsp.period_ns) if args.floor_s > 0 else None
        loop = ServoLoop(config, board, dpram)
        board.activate()
        end_ns = None if args.duration_s is None else now_ns() + seconds_to_ns(args.duration_s)

        def should_stop() -> bool:
            return stop["signal"] is not None or (end_ns is not None and now_ns() >= end_ns)

        gc.collect()
        gc.freeze()
        gc.disable()
        dpram.beat(now_ns())      # a PC that attaches at "ready" finds the heartbeat fresh
        print(f"spm dsp: ready (pid {os.getpid()}, segment {dpram.segment.path})",
              file=sys.stderr, flush=True)
        try:
            why = loop.serve(None, should_stop)
            at_rest = loop.stop()
        finally:
            gc.enable()
            gc.unfreeze()
        if why == "orphaned":
            print("spm dsp: no PC and no launcher left: stopping by itself", file=sys.stderr)
        elif why == "peer_corrupt":
            print(f"spm dsp: PEER_CORRUPT: {loop.corrupt}; stopped in control, the segment "
                  "is not trusted again", file=sys.stderr)
        if not at_rest:
            print("spm dsp: the controlled stop timed out; amplifiers off", file=sys.stderr)
        print(loop.summary(), flush=True)
        if floor is not None:
            print(floor.line(), flush=True)
        if args.timing_json:
            write_timing_json(args.timing_json, loop, floor, rt)
        return 1 if why in ("peer_corrupt", "internal") else 0
    finally:
        if board is not None:
            board.close()
        dpram.close()
