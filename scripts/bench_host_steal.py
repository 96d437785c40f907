"""Does this machine's host take the CPU away? A bare 1 ms loop (SCHED_FIFO where permitted)
for ``--seconds``, and for every wake-up more than ``--gap-ms`` late the steal time Linux
counted on the loop's CPUs over that gap (``shared.host_steal``: /proc/stat, 10 ms units).

A gap whose steal matches it is the VM's host (on the shared 2-vCPU VMs: 100 ms at a time,
its CPU quota period): the emulated board pauses over it (docs/servo.md, "Host pauses"). A gap
without steal is the guest's own: another real-time task, RT throttling, a stopped process.

    .venv/bin/python scripts/bench_host_steal.py [--seconds 30] [--gap-ms 10] [--priority 50]
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from _timing import load_average  # noqa: E402 - scripts/_timing.py

from shared.clock import now_ns, sleep_until_ns  # noqa: E402
from shared.host_steal import STEAL_RESOLUTION_NS, StealMeter  # noqa: E402

_PERIOD_NS = 1_000_000


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--gap-ms", type=float, default=10.0)
    ap.add_argument("--priority", type=int, default=50, help="SCHED_FIFO priority (0: none)")
    args = ap.parse_args(argv)
    if not 0 < args.seconds <= 3600:
        ap.error(f"--seconds: found {args.seconds:g}, expected 0 < s <= 3600")
    scheduler = "SCHED_OTHER"
    if args.priority > 0:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(args.priority))
            scheduler = f"SCHED_FIFO {args.priority}"
        except (OSError, AttributeError) as e:
            scheduler = f"SCHED_OTHER (SCHED_FIFO refused: {e})"
    meter = StealMeter()
    if not meter.available:
        print("this kernel counts no steal time (/proc/stat): nothing to tell", flush=True)
    gap_ns = round(args.gap_ms * 1e6)
    start = deadline = now_ns()
    end = start + round(args.seconds * 1e9)
    wakes, gaps, stolen_total = 0, [], 0
    meter.stolen_ns()
    while deadline < end:
        deadline += _PERIOD_NS
        late = sleep_until_ns(deadline)
        wakes += 1
        if late >= gap_ns:
            stolen = meter.stolen_ns()
            gaps.append(((now_ns() - start) * 1e-9, late, stolen))
            stolen_total += stolen
        elif wakes % 100 == 0:
            meter.stolen_ns()            # a fresh baseline: a gap's steal is its own
        if late >= _PERIOD_NS:
            deadline += late // _PERIOD_NS * _PERIOD_NS
    load = load_average()
    explained = sum(1 for _, late, st in gaps if st >= late - STEAL_RESOLUTION_NS)
    print(f"{wakes} wake-ups in {args.seconds:g} s at {scheduler}, load {load}: {len(gaps)} "
          f"gaps >= {args.gap_ms:g} ms, {explained} of them with as much steal (the host's)")
    for t, late, st in gaps:
        print(f"  t {t:7.2f} s  gap {late / 1e6:7.1f} ms  steal {st / 1e6:6.0f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
