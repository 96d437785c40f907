"""``python -m pc_host.soak._bare_floor --seconds S --period-ns P [real-time options]``:
the project's bare paced loop (shared.latency.measure_floor) with the DSP's real-time
settings, its Floor as one JSON line on stdout (spm soak's floor where cyclictest is not
installed)."""

from __future__ import annotations

import argparse
import json

from shared import realtime
from shared.latency import measure_floor


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, required=True)
    ap.add_argument("--period-ns", type=int, required=True)
    realtime.add_arguments(ap)
    args = ap.parse_args(argv)
    if not 0 < args.seconds <= 3600 or args.period_ns <= 0:
        ap.error(f"found --seconds {args.seconds:g} --period-ns {args.period_ns}, expected "
                 "0 < seconds <= 3600 and a period > 0")
    with realtime.apply(realtime.options_of(args)) as applied:
        floor = measure_floor(args.seconds, args.period_ns)
    print(json.dumps({**floor.as_dict(), "refused": applied.refused}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
