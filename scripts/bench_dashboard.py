"""Benchmark of the live dashboard's calls: feeding it (the run-log sink's interface), building
the view, and a redraw on a terminal console, as spm run and spm monitor make them.

    PYTHONPATH=. .venv/bin/python scripts/bench_dashboard.py [--calls 2000]

A redraw happens 4 times a second from the caller's thread (the PC's loop in spm run), so
its cost is a pause of that loop: keep it near a millisecond. Wall clock on a shared, noisy
VM: read medians, compare ratios taken in one run.
"""

from __future__ import annotations

import argparse
import io

import numpy as np
from _timing import per_call_us, summary  # scripts/_timing.py
from rich.console import Console

from pc_host.dashboard import DashboardState, LiveDashboard
from shared.config import load_config
from tests.pc_host.dashboard.telemetry_rows import rows


def batches(n_rows: int, count: int, rng) -> list[tuple[np.ndarray]]:
    """``count`` consecutive batches of ``n_rows`` TELEMETRY rows, RUNNING, with noise."""
    return [(rows(k * n_rows + np.arange(n_rows), e_m=rng.normal(0, 1e-5, (n_rows, 6)),
                  u_n=rng.normal(0, 300, (n_rows, 6)),
                  lateness_ns=rng.integers(0, 50_000, n_rows)),) for k in range(count)]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--calls", type=int, default=2000)
    args = p.parse_args()
    rng = np.random.default_rng(0)
    state = DashboardState(load_config())
    print(summary("telemetry(50 rows)", per_call_us(state.telemetry, batches(50, args.calls, rng))))
    big = batches(1024, max(1, args.calls // 8), rng)
    print(summary("telemetry(1024 rows)", per_call_us(state.telemetry, big)))
    state.pc_status({"state": "running", "dsp_tick": 0, "last_tick": 10**9,
                     "phases": {"track": [0, 10**9]}, "cycle_ns": {"p50": 16_000,
                                                                    "p99": 47_000}}, 0)
    n = max(1, args.calls // 4)
    print(summary("render()", per_call_us(state.render, [()] * n)))
    print(summary("log_line()", per_call_us(state.log_line, [()] * n)))
    console = Console(file=io.StringIO(), width=120, force_terminal=True)
    with LiveDashboard(state, console) as dash:
        print(summary("redraw on a terminal (LiveDashboard.draw)",
                      per_call_us(dash.draw, [()] * n)))


if __name__ == "__main__":
    main()
