"""Child processes of the DPRAM tests (module-level functions, for the spawn start method).

``child(target, *args)`` starts one and always reaps it: joined, or killed and joined.
``wait_beating(dp, event)``: a creator waits for its child while beating, as a live side
does (a spawned child imports for seconds on a loaded machine: a creator that only waited
looked stale to the child's attach, whose limit is ``heartbeat_timeout_s``).
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import os
import signal
import time

import numpy as np

from shared import records
from shared.dpram import Dpram, Side

CTX = mp.get_context("spawn")
JOIN_S = 30.0
BEAT_S = 0.05      # a waiting creator's heartbeat period (the heartbeat timeout is 1 s)


@contextlib.contextmanager
def child(target, *args):
    """Run ``target(*args)`` in a spawned process; join it when the test's body is done (up
    to JOIN_S), kill it at once when the body failed, and always reap it."""
    proc = CTX.Process(target=target, args=args, daemon=True)
    proc.start()
    done = False
    try:
        yield proc
        done = True
    finally:
        if done and proc.is_alive():
            proc.join(JOIN_S)
        if proc.is_alive():
            os.kill(proc.pid, signal.SIGKILL)
            proc.join(JOIN_S)
        proc.close()


def wait_beating(dp, event, timeout_s: float = JOIN_S) -> bool:
    """Wait up to ``timeout_s`` for ``event`` (a multiprocessing Event), beating ``dp``'s
    heartbeat at least every BEAT_S meanwhile; whether it was set."""
    deadline = time.monotonic() + timeout_s
    while True:
        dp.beat(time.perf_counter_ns())
        if event.wait(BEAT_S):
            return True
        if time.monotonic() > deadline:
            return False


def write_feedback(cfg, n_writes: int, ready, go) -> None:
    """DSP side: write the feedback mailbox ``n_writes`` times as fast as it can; every
    8-byte word of write k (padding too) is k, so that a reader can check any copy."""
    dp = Dpram.attach(cfg, Side.DSP)
    try:
        rec = np.zeros((), records.SERVO_FEEDBACK)
        words = rec.reshape(1).view(np.uint64)
        write = dp.feedback.write
        ready.set()
        go.wait(JOIN_S)
        for k in range(1, n_writes + 1):
            words[:] = k
            write(rec)
    finally:
        dp.close()


def push_setpoints(cfg, n_entries: int, ready) -> None:
    """PC side of a FIFO attached (not created) here: push ticks 0..n-1 in order, retrying a
    full FIFO (bounded: gives up after 60 s)."""
    dp = Dpram.attach(cfg, Side.PC)
    try:
        sp = np.zeros((), records.SETPOINT)
        ready.set()
        deadline = time.monotonic() + 60
        k = 0
        while k < n_entries and time.monotonic() < deadline:
            sp["tick"] = k
            sp["l_d_m"] = k * 1e-3
            if dp.setpoints.push(sp) == 0:
                k += 1
    finally:
        dp.close()


def hold(cfg, side: Side, create: bool, ready, release) -> None:
    """Create or attach as ``side``, beat, signal ready, then wait to be released (or
    killed); a clean exit closes."""
    dp = (Dpram.create if create else Dpram.attach)(cfg, side)
    try:
        ready.set()
        deadline = time.monotonic() + JOIN_S
        while not release.wait(0.05) and time.monotonic() < deadline:
            dp.beat(time.perf_counter_ns())
    finally:
        dp.close()


def ring_after(cfg, delay_s: float, ready, n: int) -> None:
    """DSP side: after ``delay_s``, write feedback stamped with the time and ring, ``n``
    times, ``delay_s`` apart."""
    dp = Dpram.attach(cfg, Side.DSP)
    try:
        fb = np.zeros((), records.SERVO_FEEDBACK)
        ready.set()
        for k in range(n):
            time.sleep(delay_s)
            fb["tick"] = k
            fb["t_ns"] = time.perf_counter_ns()
            dp.feedback.write(fb)
            dp.bell.ring()
    finally:
        dp.close()
