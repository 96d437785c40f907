"""Benchmark of the PC process: the whole model cycle in the running host loop, against a
fake DSP process serving 1 kHz ticks (tests/pc_host/host/fake_dsp.py).

Reports the cycle (feedback mailbox read -> FK -> X_dot -> M, V, G -> dynamics mailbox
write) median and p99, the model's age at the DSP (from its telemetry) and the PC's CPU
share over the run (process_time / wall time: the host waits on the doorbell, never spins).
Targets (issue 11): cycle median <= 25 us, p99 <= 100 us; model age median <= 1 tick, p99
<= 3 ticks; CPU <= 25 % of a core.

    PYTHONPATH=$PWD .venv/bin/python scripts/bench_pc_host.py [--seconds 5] [--delay-ms 0]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from pc_host.host import PcHost  # noqa: E402
from pc_host.trajectory import load_trajectory  # noqa: E402
from shared.config import load_config  # noqa: E402
from shared.dpram import segment_path  # noqa: E402


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seconds", type=float, default=5.0, help="tracking time (paper-smooth)")
    p.add_argument("--delay-ms", type=float, default=0.0, help="host.model_delay_s, ms")
    args = p.parse_args()
    overrides = [f"dpram.instance='bench-pc-{os.getpid()}'", "host.settle_s=0.1",
                 f"host.model_delay_s={args.delay_ms / 1e3}"]
    config = load_config(None, overrides)
    sets = [x for o in overrides for x in ("--set", o)]
    dsp = subprocess.Popen([sys.executable, "-m", "tests.pc_host.host.fake_dsp", *sets,
                            "--seconds", str(args.seconds + 10)], cwd=REPO,
                           env={**os.environ, "PYTHONPATH": str(REPO)})
    try:
        path = segment_path(config.dpram.instance)
        for _ in range(500):
            if os.path.exists(path):
                break
            time.sleep(0.01)
        time.sleep(0.3)
        host = PcHost(config, load_trajectory("paper-smooth"), duration_s=args.seconds)
        r = host.run()
    finally:
        dsp.terminate()
        dsp.wait(10)
    c, a = r.cycle_ns, r.model_age_ticks
    print(f"outcome: {r.outcome}; {r.models} models, {r.pushed} setpoints")
    print(f"cycle (read -> FK -> X_dot -> M,V,G -> write): median {c['p50'] / 1e3:.1f} us, "
          f"p99 {c['p99'] / 1e3:.1f} us, max {c['max'] / 1e3:.1f} us   (target 25 / 100 us)")
    print(f"model age at the DSP: median {a['p50']}, p99 {a['p99']}, max {a['max']} ticks   "
          "(target 1 / 3)")
    print(f"PC CPU share over the run: {100 * r.cpu_share:.1f} % of a core   (target <= 25 %)")
    print(f"telemetry: {r.telemetry_read} read, {r.telemetry_lost} lost")
    return r.exit_code


if __name__ == "__main__":
    raise SystemExit(main())
