"""Long trajectories through ``spm check``: wall time and peak memory of the whole command.

For each sample count N, runs ``spm check ptp:x=20mm,z=10mm,beta=2deg,T=... --rate-hz 1000``
(a move N - 1 ms long, so N grid samples at 1 kHz, plus the move's 67 feature instants) in
a child process, and prints its exit code, wall time, samples per second and peak resident
memory (the child's own ``ru_maxrss``). The check works in chunks, so memory should stay
flat from 1e6 to 1e7 samples while time grows linearly.

    python scripts/bench_feasibility.py [--samples 1000000 10000000] [--timeout 1200]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def run_check(samples: int, timeout_s: float) -> tuple[int, float, float]:
    """(exit code, wall s, peak RSS MB) of one ``spm check`` of ``samples`` samples."""
    spec = f"ptp:x=20mm,z=10mm,beta=2deg,T={(samples - 1) / 1000.0!r}"
    env = dict(os.environ, PYTHONPATH=str(REPO))
    t0 = time.perf_counter()
    child = subprocess.Popen([sys.executable, "-m", "pc_host.cli", "check", spec,
                              "--rate-hz", "1000"], cwd=REPO, env=env,
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = t0 + timeout_s
    while True:                      # bounded: the child is killed at the deadline
        pid, status, usage = os.wait4(child.pid, os.WNOHANG)
        if pid:
            break
        if time.perf_counter() > deadline:
            child.kill()
            pid, status, usage = os.wait4(child.pid, 0)
            break
        time.sleep(0.05)
    child.returncode = os.waitstatus_to_exitcode(status)   # reaped here, not by Popen
    wall = time.perf_counter() - t0
    return child.returncode, wall, usage.ru_maxrss / 1024.0   # ru_maxrss is KiB on Linux


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--samples", type=int, nargs="+", default=[1_000_000, 10_000_000])
    p.add_argument("--timeout", type=float, default=1200.0, help="per run, s")
    args = p.parse_args()
    code, wall, rss = run_check(1001, args.timeout)      # compiles and caches the kernels
    print(f"{'1e3 (warm-up)':>14}: exit {code}, {wall:7.1f} s, peak RSS {rss:7.0f} MB")
    for n in args.samples:
        code, wall, rss = run_check(n, args.timeout)
        print(f"{n:>14.0e}: exit {code}, {wall:7.1f} s ({n / wall / 1e3:6.0f} k samples/s), "
              f"peak RSS {rss:7.0f} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
