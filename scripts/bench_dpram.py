"""Benchmark of the dual-port RAM: every hot-path call, hot and in a paced 1 kHz loop, without
and with the crc32 guard, the guard's own cost, and the doorbell's wake-up latency between two
processes.

    PYTHONPATH=. .venv/bin/python scripts/bench_dpram.py [--ticks 3000] [--rings 2000]

Targets (issue 9): in the 1 kHz loop every call's median <= 2 us and p99 <= 20 us. Wall clock
on a shared, noisy VM: read medians, compare ratios taken in one run.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import time
import zlib

import numpy as np
from _timing import per_call_us, summary  # scripts/_timing.py

from shared import records
from shared.clock import sleep_until_ns
from shared.config._dpram import DpramConfig
from shared.dpram import Dpram, Side, Status


def hot_path_calls(pc: Dpram, dsp: Dpram) -> dict:
    """name -> zero-argument call, each on caller-owned records, as the two sides make them."""
    rec = {name: (np.zeros((), dt), np.zeros((), dt)) for name, dt in
           (("fb", records.SERVO_FEEDBACK), ("dyn", records.DYNAMICS),
            ("sp", records.SETPOINT), ("tel", records.TELEMETRY))}

    def push_pop():  # keeps the FIFO level steady: a push and a pop, timed apart below
        dsp.setpoints.pop(rec["sp"][1])

    return {
        "(empty call: the floor)": (lambda: None, None),
        "feedback write (DSP, 272 B)": (lambda: dsp.feedback.write(rec["fb"][0]), None),
        "feedback read (PC)": (lambda: pc.feedback.read(rec["fb"][1]), None),
        "dynamics write (PC, 520 B)": (lambda: pc.dynamics.write(rec["dyn"][0]), None),
        "dynamics read (DSP)": (lambda: dsp.dynamics.read(rec["dyn"][1]), None),
        "fifo push (PC, 152 B)": (lambda: pc.setpoints.push(rec["sp"][0]), push_pop),
        "fifo pop (DSP)": (lambda: dsp.setpoints.pop(rec["sp"][1]),
                           lambda: pc.setpoints.push(rec["sp"][0])),
        "telemetry write (DSP, 640 B)": (lambda: dsp.telemetry.write(rec["tel"][0]), None),
        "telemetry read (PC)": (lambda: pc.telemetry.read(rec["tel"][1]),
                                lambda: dsp.telemetry.write(rec["tel"][0])),
        "heartbeat (either side)": (lambda: dsp.beat(time.perf_counter_ns()), None),
    }


def timed(call, before, n: int) -> np.ndarray:
    """Wall time of ``call``, back to back, n times, us; ``before`` (untimed) keeps the block
    fed (a FIFO to pop, a ring to read)."""
    out = np.empty(n)
    for k in range(n):
        if before is not None:
            before()
        t0 = time.perf_counter_ns()
        status = call()
        out[k] = (time.perf_counter_ns() - t0) / 1e3
        if status not in (None, Status.OK, Status.SAME):
            raise RuntimeError(f"status {status!r} in the benchmark")
    return out


def paced(calls: dict, n: int) -> dict:
    """Every call once per 1 ms tick, in turn, right after the wake-up, as a servo tick makes
    them (both sides' calls here, in one process), n ticks; us per call. The first, an empty
    call, is the floor: what any Python call costs first thing after a sleep on this VM."""
    out = {name: np.empty(n) for name in calls}
    deadline = time.perf_counter_ns()
    for k in range(n):
        deadline += 1_000_000
        sleep_until_ns(deadline)
        for name, (call, before) in calls.items():
            if before is not None:
                before()
            t0 = time.perf_counter_ns()
            call()
            out[name][k] = (time.perf_counter_ns() - t0) / 1e3
    return out


def crc_share() -> None:
    print("crc32 guard (zlib.crc32 over the record's bytes; a write computes one, a read one):")
    for name, dt in (("setpoint", records.SETPOINT), ("servo_feedback", records.SERVO_FEEDBACK),
                     ("dynamics", records.DYNAMICS), ("telemetry", records.TELEMETRY)):
        view = memoryview(np.zeros(1, dt).view(np.uint8))
        print(summary(f"  crc32 {name} ({dt.itemsize} B)",
                      per_call_us(zlib.crc32, [(view,)] * 20000)))


def ringer(cfg, n: int, ready, go) -> None:
    """The DSP side of the wake-up benchmark: at 1 kHz, stamp, write feedback, ring."""
    dp = Dpram.attach(cfg, Side.DSP)
    try:
        fb = np.zeros((), records.SERVO_FEEDBACK)
        ready.set()
        go.wait(30)
        deadline = time.perf_counter_ns()
        for k in range(n):
            deadline += 1_000_000
            sleep_until_ns(deadline)
            fb["tick"] = k
            fb["t_ns"] = time.perf_counter_ns()
            dp.feedback.write(fb)
            dp.bell.ring()
    finally:
        dp.close()


def doorbell_latency(cfg, pc: Dpram, n: int) -> None:
    ctx = mp.get_context("spawn")
    ready, go = ctx.Event(), ctx.Event()
    proc = ctx.Process(target=ringer, args=(cfg, n, ready, go), daemon=True)
    pc.beat(time.perf_counter_ns())  # a creator that has not beaten for 1 s looks dead
    proc.start()
    try:
        if not ready.wait(30):
            raise RuntimeError("the ringing process did not attach")
        out = np.zeros((), records.SERVO_FEEDBACK)
        lat = np.empty(n)
        k = 0
        go.set()
        deadline = time.monotonic() + 30 + n * 2e-3
        # Until the ringer is done and its last ring answered; bounded by the deadline.
        while k < n and time.monotonic() < deadline:
            if pc.bell.wait(100_000_000):
                woke = time.perf_counter_ns()
                pc.beat(woke)
                if pc.feedback.read(out) == Status.OK:
                    lat[k] = (woke - int(out["t_ns"])) / 1e3
                    k += 1
            elif not proc.is_alive():
                break
        print(f"\ndoorbell: DSP stamps, writes feedback, rings at 1 kHz; PC waits in poll(); "
              f"{n} rings, {pc.bell.wakes} wakes, {k} with new feedback (us):")
        print(summary("  stamp -> PC awake (incl. mailbox write)", lat[:k]))
    finally:
        proc.join(30)
        if proc.is_alive():
            proc.kill()
            proc.join(30)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ticks", type=int, default=3000, help="paced 1 kHz calls of each kind")
    ap.add_argument("--hot", type=int, default=20000, help="back-to-back calls of each kind")
    ap.add_argument("--rings", type=int, default=2000, help="doorbell rings at 1 kHz")
    args = ap.parse_args()
    for checksum in ("off", "on"):
        cfg = DpramConfig(instance=f"bench-{os.getpid()}", checksum=checksum)
        with Dpram.create(cfg) as pc, Dpram.attach(cfg) as dsp:
            calls = hot_path_calls(pc, dsp)
            print(f"crc32 guard {checksum}; hot: back to back, {args.hot} calls each (us)")
            for name, (call, before) in calls.items():
                print(summary(f"  {name}", timed(call, before, args.hot)))
            print(f"crc32 guard {checksum}; paced: each call once per 1 ms tick, {args.ticks} "
                  f"ticks (us); target median <= 2, p99 <= 20")
            for name, us in paced(calls, args.ticks).items():
                print(summary(f"  {name}", us))
            print()
    crc_share()
    cfg = DpramConfig(instance=f"bench-{os.getpid()}")
    with Dpram.create(cfg) as pc:
        doorbell_latency(cfg, pc, args.rings)


if __name__ == "__main__":
    main()
