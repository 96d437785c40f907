"""The DSP process (``python -m dsp_node``, launched by ``spm dsp``): set-up, the loop, the end.

Start, in this order, so that nothing slow comes before the instance is held and every
signal is answered: the signal handlers and the tie to the launcher (shared.lifeline: the
kernel's death signal, and ``--launcher-pid`` checked); the configuration; the instance
lock (shared.instance_lock: a second DSP is refused at once, also while this one compiles);
the dual-port RAM created as the DSP side (a stale segment is recovered; a live one
refused); then the slow part: the kernels loaded ("compiling kernels (once per checkout)"
on stderr when numba has to compile them), the board opened in real time, configured
(homed at the reference pose) and activated, every kernel run once; the real-time settings
that are permitted (shared.realtime: SCHED_FIFO, CPU affinity, mlockall, a CPU wake-up
latency request if asked; one warning naming those that are not); the garbage collector
frozen and disabled; then "ready" on stderr and ticks in IDLE until a PC arms it.

Signals (SIGINT, SIGTERM, SIGHUP): during the start-up the handler raises ``Interrupted``
out of whatever runs (an import that compiles included: numba returns to Python between
its passes), the finally clauses remove the board, the segment and the lock, exit 130;
once serving, it asks the loop for a controlled stop. Each is acknowledged on stderr at
once ("stopping: ...").

End and exit code: 0 after a requested stop (a signal, or ``--duration-s``); 1 after a
self-stop (orphaned: no PC and no launcher, ServoLoop.orphaned; the launcher gone: its
death signal; a PEER_CORRUPT segment or an INTERNAL error of the loop's, ServoLoop.serve's
"peer_corrupt" and "internal", and any other end reason), or a servo left in FAULT;
130 for a start-up interrupted by a signal; 2 for bad input (the configuration). A
controlled stop, the board closed, the segment and the lock removed, the timing summary
printed.
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import signal
import sys

from shared import dsp_command, lifeline, realtime
from shared.errors import SpmError
from shared.files import write_text_atomically

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
EXIT_INTERRUPTED = 130


class Interrupted(BaseException):
    """A stop signal during the start-up (a BaseException: no ``except Exception`` of the
    code it interrupts may swallow it)."""


class _Stop:
    """The process's stop request, set by the signal handler. ``raising``: the start-up's
    slow phases are under way; a signal then raises Interrupted at once."""

    def __init__(self, launcher_pid: int | None):
        self.launcher_pid = launcher_pid
        self.signal: int | None = None
        self.orphaned = False
        self.raising = True

    def handle(self, signum, _frame) -> None:
        first = self.signal is None
        self.signal = signum
        self.orphaned |= lifeline.launcher_gone(self.launcher_pid)
        if first:
            why = ("the launcher is gone" if self.orphaned else
                   f"{signal.Signals(signum).name} received")
            os.write(2, f"spm dsp: stopping: {why}\n".encode())
        if self.raising:
            raise Interrupted(signum)

    def check(self) -> None:
        """Between two phases: raise Interrupted if a stop was asked meanwhile."""
        if self.signal is not None:
            raise Interrupted(self.signal)


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="spm dsp", description="the DSP servo process")
    p.add_argument("--config", metavar="FILE", help="TOML laid over the built-in defaults")
    p.add_argument("--set", metavar="SECTION.KEY=VALUE", action="append", default=[],
                   dest="overrides", help="override one key (TOML value); repeatable")
    dsp_command.add_arguments(p)
    return p


def warm_up(config, board) -> None:
    """Compile and run every kernel and every path of the tick once, before "ready". Of the
    PC's kinematics and dynamics the DSP calls one entry point, its start model's (loaded by
    ServoCore): loading the others would compile them here on a new checkout."""
    import numpy as np

    from dsp_node._kernels import warm
    from dsp_node._servo import ServoCore
    from hal._kernels import warm as board_warm
    from shared.records import SETPOINT

    warm()
    board_warm()         # loaded when the board was built; run once here like the others
    scratch = ServoCore(config)
    fb = board.feedback.record.copy()
    sp = np.zeros((), SETPOINT)
    sp["l_d_m"] = fb["leg_length_m"]
    for i in range(20):
        scratch.step(fb, sp if i % 2 else None, None, 0, True, i * config.dsp.period_ns)


def write_timing_json(path: str, loop, floor, rt: realtime.Applied) -> None:
    """The loop's timing, the floor and the real-time settings refused or held as JSON (for
    a launcher's run report); written beside and renamed, so a reader never sees half a
    file."""
    from shared.latency import Quantiles

    t = loop.timing
    doc = {"ticks": t.ticks, "overruns": t.overruns,
           "host_pauses": {"count": loop.host_pauses, "paused_ns": loop.paused_ns,
                           "longest_ns": loop.longest_pause_ns,
                           "measured": loop.steal_measured},
           "lateness_ns": Quantiles.of(t.lateness).as_dict(),
           "compute_ns": Quantiles.of(t.compute).as_dict(),
           "idle_watchdog_rearms": loop.core.supervisor.idle_rearms,
           "internal_errors": loop.internal_errors,
           "floor": None if floor is None else floor.as_dict(),
           "realtime": {"refused": rt.refused, "cpu_latency_us": rt.cpu_latency_us}}
    write_text_atomically(path, json.dumps(doc, indent=1) + "\n")


def main(argv=None) -> int:
    args = parser().parse_args(argv)
    stop = _Stop(args.launcher_pid)
    for sig in STOP_SIGNALS:
        signal.signal(sig, stop.handle)
    try:
        if lifeline.bind_to_launcher(args.launcher_pid):
            print(f"spm dsp: the launcher (PID {args.launcher_pid}) is gone already: not "
                  "starting", file=sys.stderr)
            return 1
        return _run(args, stop)
    except Interrupted:
        stop.raising = False
        print("spm dsp: stopped during the start-up (nothing left behind)", file=sys.stderr)
        return 1 if stop.orphaned else EXIT_INTERRUPTED
    except SpmError as exc:
        stop.raising = False
        print(f"spm dsp: {exc}", file=sys.stderr)
        return 2 if isinstance(exc, ValueError) else 1


def warm_kernels(argv) -> int:
    """Load the DSP's own kernels (the servo tick's, the board's, the latency recorder's:
    pc_host.run._warm.DSP_KERNELS), then the entry points ``--load`` names (MODULE:NAME, the
    launcher's share of the PC's that this compiles beside it) and exit: 0 loaded, 130
    interrupted, 1 launcher gone.
    ``argv``: ``[--launcher-pid PID] [--load MODULE:NAME ...]``."""
    p = argparse.ArgumentParser(prog="python -m dsp_node --warm-up")
    p.add_argument("--launcher-pid", type=int, default=None)
    p.add_argument("--load", nargs="*", default=[], metavar="MODULE:NAME")
    args = p.parse_args(argv)
    stop = _Stop(args.launcher_pid)
    for sig in STOP_SIGNALS:
        signal.signal(sig, stop.handle)
    try:
        # SIGKILL at the launcher's death: this process holds nothing to clean up (numba
        # renames its cache files into place), and a handler would wait for the LLVM pass
        # under way to return (2-3 s on a loaded machine).
        if lifeline.bind_to_launcher(args.launcher_pid, signal.SIGKILL):
            return 1
        import importlib

        import shared._hdr_kernels  # noqa: F401
        from dsp_node._kernels import warm
        from hal._kernels import warm as board_warm
        from shared.numba_cache import load

        warm()                       # the calls from Python compile for their own types
        board_warm()
        # Last: by then the launcher's own share (its cycle first) has cached the kernels
        # these call too (legs, inversion, wrench).
        for entry in args.load:
            module, name = entry.split(":")
            load(getattr(importlib.import_module(module), name))
    except Interrupted:
        return 1 if stop.orphaned else EXIT_INTERRUPTED
    return 0


def _announce_compile() -> None:
    print("spm dsp: compiling kernels (once per checkout; about a minute on a new one)",
          file=sys.stderr, flush=True)


def _run(args, stop: _Stop) -> int:
    from shared.config import load_config
    from shared.dpram import Dpram, Side
    from shared.instance_lock import InstanceLock

    config = load_config(args.config, args.overrides)
    lock = InstanceLock.take(config.dpram.instance)
    try:
        stop.check()
        dpram = Dpram.create(config.dpram, Side.DSP)
        try:
            return _serve(args, stop, config, dpram)
        finally:
            dpram.close()
    finally:
        lock.release()


def _serve(args, stop: _Stop, config, dpram) -> int:
    from shared.numba_cache import on_first_compile

    if dpram.segment.replaced:
        print(f"spm dsp: {dpram.segment.replaced}", file=sys.stderr)
    on_first_compile(_announce_compile)
    # The kernels load (or compile) with these modules.
    from dsp_node._loop import ServoLoop
    from dsp_node._supervisor import FAULT
    from hal import create_board
    from shared.clock import now_ns, seconds_to_ns
    from shared.latency import measure_floor

    board = None
    try:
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
        loop = ServoLoop(config, board, dpram, launcher_pid=args.launcher_pid)
        stop.raising = False                 # from here a signal asks the loop to stop
        stop.check()
        board.activate()
        end_ns = None if args.duration_s is None else now_ns() + seconds_to_ns(args.duration_s)

        def should_stop() -> bool:
            return stop.signal is not None or (end_ns is not None and now_ns() >= end_ns)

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
        if why == "orphaned" and loop.pc_lost_active and not stop.orphaned:
            print("spm dsp: the PC vanished mid-run and none came back within "
                  "supervisor.orphan_timeout_s: stopping by itself", file=sys.stderr)
        elif why == "orphaned" or stop.orphaned:
            print("spm dsp: no PC and no launcher left: stopping by itself", file=sys.stderr)
        elif why == "peer_corrupt":
            print(f"spm dsp: PEER_CORRUPT: {loop.corrupt}; stopped in control, the segment "
                  "is not trusted again", file=sys.stderr)
        elif why != "stopped":
            print(f"spm dsp: stopped by itself ({why})", file=sys.stderr)
        if not at_rest:
            print("spm dsp: the controlled stop timed out; amplifiers off", file=sys.stderr)
        print(loop.summary(), flush=True)
        if floor is not None:
            print(floor.line(), flush=True)
        if args.timing_json:
            write_timing_json(args.timing_json, loop, floor, rt)
        requested = why == "stopped" and not stop.orphaned
        return 0 if requested and loop.core.state != FAULT and at_rest else 1
    finally:
        if board is not None:
            board.close()
