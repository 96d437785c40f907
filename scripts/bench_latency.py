"""Benchmark of the latency recorders: hdrh's pure-Python ``record_value`` against the
compiled ``shared.latency.Recorder``, and ``LoopTiming.record`` (the servo tick's two values)
before (two hdrh calls, as up to main 08ddff5) and after (one compiled call), hot and one a
tick in a paced 1 kHz loop.

    PYTHONPATH=. .venv/bin/python scripts/bench_latency.py [--calls 200000] [--ticks 2000]

Hot: a batch of calls timed as one, ns a record (median and p99 over the batches). Paced:
each call timed alone, one a tick (the tick's code and data fall out of the caches between
ticks). Wall clock on a shared, noisy VM: read medians, compare the ratios of one run.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from _timing import paced_us, summary  # scripts/_timing.py

from dsp_node._timing import LoopTiming
from shared.latency import Recorder, new_histogram, record_into


class OldLoopTiming:
    """LoopTiming.record as it was: two hdrh record_value calls and a tick count."""

    def __init__(self) -> None:
        self.lateness, self.compute, self.ticks = new_histogram(), new_histogram(), 0

    def record(self, lateness_ns: int, compute_ns: int) -> None:
        self.lateness.record_value(max(lateness_ns, 1))
        self.compute.record_value(max(compute_ns, 1))
        self.ticks += 1


def _values(n: int, seed: int = 0) -> list[int]:
    """Tick-like ns: log-normal around 30 us, a tail to milliseconds."""
    rng = np.random.default_rng(seed)
    return rng.lognormal(np.log(30_000), 0.6, n).astype(np.int64).tolist()


def hot_ns(fn, values: list[int], pairs: bool, batch: int = 1000) -> np.ndarray:
    """ns a call of ``fn(v)`` (or ``fn(v, v)``), each batch of ``batch`` calls timed as one,
    less an empty loop's time."""
    out = []
    for k in range(0, len(values) - batch + 1, batch):
        chunk = values[k:k + batch]
        t0 = time.perf_counter_ns()
        for v in chunk:
            pass
        t1 = time.perf_counter_ns()
        if pairs:
            for v in chunk:
                fn(v, v)
        else:
            for v in chunk:
                fn(v)
        t2 = time.perf_counter_ns()
        out.append(((t2 - t1) - (t1 - t0)) / batch)
    return np.asarray(out)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=200_000, help="hot calls of each")
    ap.add_argument("--ticks", type=int, default=2000, help="paced ticks of each (1 ms)")
    args = ap.parse_args(argv)
    values = _values(args.calls)
    h, r, row = new_histogram(), Recorder(), Recorder().row
    old, new = OldLoopTiming(), LoopTiming()
    rows = [
        ("hdrh record_value", h.record_value, False),
        ("Recorder.record", r.record, False),
        ("record_into(row, v)", lambda v: record_into(row, v), False),
        ("LoopTiming.record before (2 x hdrh)", old.record, True),
        ("LoopTiming.record after (compiled)", new.record, True),
    ]
    print(f"hot: ns a record, {args.calls} calls in batches of 1000 (median, p99 of batches)")
    med = {}
    for name, fn, pairs in rows:
        hot_ns(fn, values[:10_000], pairs)              # warm
        ns = hot_ns(fn, values, pairs)
        med[name] = float(np.median(ns))
        print(f"  {name:<38} median {med[name]:7.0f} ns  p99 {np.percentile(ns, 99):7.0f} ns")
    print(f"  ratios: hdrh / Recorder {med[rows[0][0]] / med[rows[1][0]]:.1f}x, "
          f"LoopTiming before / after {med[rows[3][0]] / med[rows[4][0]]:.1f}x")
    print(f"paced: one call a 1 ms tick, {args.ticks} ticks each, us")
    ticks = [(v, v) for v in values[:args.ticks]]
    paced = {}
    for name, fn in (("LoopTiming.record before", OldLoopTiming().record),
                     ("LoopTiming.record after", LoopTiming().record)):
        us, _ = paced_us(fn, ticks)
        paced[name] = float(np.median(us))
        print("  " + summary(name, us, 36))
    print(f"  ratio before / after (medians) "
          f"{paced['LoopTiming.record before'] / paced['LoopTiming.record after']:.1f}x")


if __name__ == "__main__":
    main()
