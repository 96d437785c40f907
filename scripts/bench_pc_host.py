"""Benchmark of the PC process: the whole model cycle in the running host loop, against the
real DSP process (``spm dsp``, the simulated board in real time) or a fake one serving 1 kHz
ticks (tests/pc_host/host/fake_dsp.py); and the lock-step harness's speed.

Reports the cycle (feedback mailbox read -> FK -> X_dot -> M, V, G -> dynamics mailbox
write) median and p99, the model's age at the DSP (from its telemetry, while RUNNING) and the
PC's CPU share over the run (process_time / wall time: the host waits on the doorbell, never
spins). Targets (issue 11): cycle median <= 25 us, p99 <= 100 us; model age median <= 1
tick, p99 <= 3 ticks; CPU <= 25 % of a core. ``--lockstep``: ticks per second of wall time
of ``run_lockstep`` on a trajectory (default ``paper``), against the 1000 of real time.

    PYTHONPATH=$PWD .venv/bin/python scripts/bench_pc_host.py [--seconds 5] [--delay-ms 0]
        [--dsp real|fake] [--set hal.watchdog.timeout_s=0.2 ...]
    PYTHONPATH=$PWD .venv/bin/python scripts/bench_pc_host.py --lockstep [--trajectory paper]
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from pc_host.host import PcHost  # noqa: E402
from pc_host.run import DspProcess  # noqa: E402
from pc_host.trajectory import load_trajectory  # noqa: E402
from shared.config import config_to_toml, load_config  # noqa: E402
from shared.dpram import segment_path  # noqa: E402
from shared.realtime import RealtimeOptions  # noqa: E402

_READY_S = 90.0


def _start_fake(overrides: list[str], seconds: float, instance: str) -> subprocess.Popen:
    """The fake DSP (tests/pc_host/host/fake_dsp.py), ready once its segment exists."""
    sets = [x for o in overrides for x in ("--set", o)]
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    fake = subprocess.Popen([sys.executable, "-m", "tests.pc_host.host.fake_dsp", *sets,
                             "--seconds", str(seconds + 10)], cwd=REPO, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    end = time.monotonic() + _READY_S
    while not os.path.exists(segment_path(instance)) and time.monotonic() < end:
        time.sleep(0.01)
    time.sleep(0.3)
    return fake


def _stop_fake(fake: subprocess.Popen) -> None:
    if fake.poll() is None:
        fake.send_signal(signal.SIGINT)
    try:
        fake.wait(20)
    except subprocess.TimeoutExpired:
        fake.kill()
        fake.wait(10)


def realtime(args) -> int:
    overrides = [f"dpram.instance='bench-pc-{os.getpid()}'", "host.settle_s=0.1",
                 f"host.model_delay_s={args.delay_ms / 1e3}", *args.overrides]
    config = load_config(None, overrides)
    with tempfile.TemporaryDirectory(prefix="bench-pc-") as tmp:
        if args.dsp == "fake":
            dsp = _start_fake(overrides, args.seconds, config.dpram.instance)
        else:       # the real DSP as spm run starts it: its output to a log, never a pipe
            path = Path(tmp) / "config.toml"
            path.write_text(config_to_toml(config))
            dsp = DspProcess(path, Path(tmp) / "dsp.log", config.dpram,
                             realtime=RealtimeOptions(mlock=False))
            dsp.start(_READY_S)
        try:
            host = PcHost(config, load_trajectory("paper-smooth"), duration_s=args.seconds)
            r = host.run()
        finally:
            if args.dsp == "fake":
                _stop_fake(dsp)
            else:
                dsp.stop()
    c, a = r.cycle_ns, r.model_age_ticks
    print(f"DSP: {args.dsp}; outcome: {r.outcome} (DSP {r.state}"
          + (f", faults {', '.join(r.faults)})" if r.faults else ")")
          + f"; {r.models} models, {r.pushed} setpoints")
    print(f"cycle (read -> FK -> X_dot -> M,V,G -> write): median {c['p50'] / 1e3:.1f} us, "
          f"p99 {c['p99'] / 1e3:.1f} us, max {c['max'] / 1e3:.1f} us   (target 25 / 100 us)")
    print(f"model age at the DSP: median {a['p50']}, p99 {a['p99']}, max {a['max']} ticks   "
          "(target 1 / 3)")
    print(f"PC CPU share over the run: {100 * r.cpu_share:.1f} % of a core   (target <= 25 %)")
    print(f"telemetry: {r.telemetry_read} read, {r.telemetry_lost} lost")
    return r.exit_code


def lockstep(args) -> int:
    from pc_host.lockstep import run_lockstep
    config = load_config(None, args.overrides)
    r = run_lockstep(config, load_trajectory(args.trajectory), duration_s=args.duration)
    c = r.cycle_ns
    print(f"lock-step {args.trajectory}: {r.outcome} (DSP {r.state}); {r.ticks} ticks "
          f"({r.ticks / 1e3:.1f} s virtual) in {r.wall_s:.2f} s wall: {r.ticks / r.wall_s:.0f} "
          f"ticks/s, {r.ticks / 1e3 / r.wall_s:.2f} x real time (check, set-up and run)")
    print(f"PC cycle in lock-step: median {c['p50'] / 1e3:.1f} us, p99 {c['p99'] / 1e3:.1f} us; "
          f"model age {r.model_age_ticks['p50']} ticks")
    return r.exit_code


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seconds", type=float, default=5.0, help="tracking time (paper-smooth)")
    p.add_argument("--delay-ms", type=float, default=0.0, help="host.model_delay_s, ms")
    p.add_argument("--dsp", choices=("real", "fake"), default="real",
                   help="spm dsp (default) or the tests' fake DSP")
    p.add_argument("--set", action="append", default=[], dest="overrides",
                   metavar="KEY=VALUE", help="a config override for both processes")
    p.add_argument("--lockstep", action="store_true", help="time run_lockstep instead")
    p.add_argument("--trajectory", default="paper", help="--lockstep's trajectory")
    p.add_argument("--duration", type=float, default=None, help="--lockstep's duration_s")
    args = p.parse_args()
    return lockstep(args) if args.lockstep else realtime(args)


if __name__ == "__main__":
    raise SystemExit(main())
