"""What the benchmarks share: wall time per call, one line of statistics, the load average.

Wall clock on a shared, noisy machine: read medians and compare ratios taken in one run.
"""

from __future__ import annotations

import os
import time

import numpy as np

from shared.clock import now_ns, sleep_until_ns


def load_average() -> str:
    """The machine's 1, 5 and 15 minute load averages, "a/b/c" (a figure's context)."""
    return "/".join(f"{x:.1f}" for x in os.getloadavg())


def per_call_us(fn, args_list, repeat: int = 1) -> np.ndarray:
    """Wall time of each call ``fn(*args)`` in microseconds, ``repeat`` passes over the list."""
    out = np.empty(repeat * len(args_list))
    k = 0
    for _ in range(repeat):
        for args in args_list:
            t0 = time.perf_counter_ns()
            fn(*args)
            out[k] = (time.perf_counter_ns() - t0) / 1e3
            k += 1
    return out


def summary(name: str, us: np.ndarray, width: int = 40) -> str:
    """``name  median .. p90 .. p99 .. max .. us (N calls)`` for the samples ``us``."""
    p50, p90, p99 = np.percentile(us, [50, 90, 99])
    return (f"{name:<{width}} median {p50:8.2f}  p90 {p90:8.2f}  p99 {p99:8.2f}  "
            f"max {us.max():9.1f} us  ({us.size} calls)")


def paced_us(fn, args_list, period_ns: int = 1_000_000,
             spin_ns: int = 150_000) -> tuple[np.ndarray, int]:
    """Wall time (us) of each call ``fn(*args)``, one per tick of a loop paced like the host's.

    Each tick waits for an absolute deadline (``next += period``, so no drift accumulates)
    with ``shared.clock.sleep_until_ns`` (sleep, then spin the last ``spin_ns``), then times
    the call alone. Returns the samples and how many deadlines had already passed when a
    tick began.
    """
    out = np.empty(len(args_list))
    late = 0
    deadline = now_ns() + period_ns
    for k, args in enumerate(args_list):
        if deadline < now_ns():
            late += 1
        sleep_until_ns(deadline, spin_ns)
        t0 = time.perf_counter_ns()
        fn(*args)
        out[k] = (time.perf_counter_ns() - t0) / 1e3
        deadline += period_ns
    return out, late
