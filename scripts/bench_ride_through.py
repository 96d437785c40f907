"""Does the PC ride through its host? ``spm run`` of a trajectory several times in a row, as a
user starts it (both processes, real time, zenoh on), optionally with the PC process stopped
(SIGSTOP) for a while mid-track; per run: exit code, outcome, the HOLDs resumed and their
causes, the PC's loop gaps (stalls > 20 ms, the longest) and the DSP's host pauses from
run.json; then how many completed and the load average before and after. Targets (issue
18): 20 of 20 runs of the paper complete at the VM's usual load; a 200 ms SIGSTOP
mid-track: the run completes, the stall reported.

    PYTHONPATH=$PWD .venv/bin/python scripts/bench_ride_through.py [--runs 20]
        [--trajectory paper] [--stall-ms 200 --stall-at-s 5] [--set host.max_resumes=0 ...]
        [--keep DIR]
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from _timing import load_average  # scripts/_timing.py

REPO = Path(__file__).resolve().parents[1]
_RUN_TIMEOUT_S = 240.0      # imports, homing, the paper's 13 s and the report, loaded


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def one_run(i: int, args, root: Path) -> dict:
    """One ``spm run`` (a SIGSTOP of ``args.stall_ms`` ``args.stall_at_s`` after its
    'running' line, if asked); its run.json's figures."""
    folder = root / f"run{i:02d}"
    sets = [f"dpram.instance='ride-{os.getpid()}-{i}'", f"telemetry.port={_free_port()}",
            *args.set]
    cmd = [sys.executable, "-m", "pc_host.cli", "run", "--trajectory", args.trajectory,
           "--out", str(folder), *[x for s in sets for x in ("--set", s)]]
    env = {**os.environ, "PYTHONPATH": str(REPO), "PYTHONUNBUFFERED": "1"}
    p = subprocess.Popen(cmd, cwd=REPO, env=env, text=True, stdout=subprocess.PIPE,
                         stderr=subprocess.STDOUT)
    lines: list[str] = []
    running = threading.Event()

    def read():
        for line in p.stdout:
            lines.append(line.rstrip("\n"))
            if line.startswith("running") or " running " in line:
                running.set()
    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    stalled_s = None
    try:
        if args.stall_ms > 0 and running.wait(_RUN_TIMEOUT_S) and p.poll() is None:
            time.sleep(args.stall_at_s)
            ended = [line for line in lines if "went to" in line and "resuming" not in line]
            if p.poll() is None and not ended:          # still tracking: stop it
                t0 = time.perf_counter()
                os.kill(p.pid, signal.SIGSTOP)
                time.sleep(args.stall_ms * 1e-3)
                os.kill(p.pid, signal.SIGCONT)
                stalled_s = time.perf_counter() - t0
        code = p.wait(_RUN_TIMEOUT_S)
    finally:
        if p.poll() is None:            # our own child, by its handle
            os.kill(p.pid, signal.SIGCONT)
            p.kill()
            p.wait(10)
        reader.join(10)
    meta_path = folder / "run.json"
    meta = json.loads(meta_path.read_text()) if meta_path.exists() else {}
    pc = meta.get("pc", {})
    return {"run": i, "exit": code, "outcome": meta.get("outcome", lines[-1:] and lines[-1]),
            "resumes": [(r["cause"], r["held_s"], r["withdrawn"]) for r in pc.get("resumes", [])],
            "stall_count": pc.get("stall_count"), "longest_gap_s": pc.get("longest_gap_s"),
            "stalls": pc.get("stalls", [])[:5], "priority": pc.get("feeding_priority"),
            "dropped": pc.get("offload_dropped"), "sigstop_s": stalled_s,
            "host_pauses": ((meta.get("timing") or {}).get("dsp") or {}).get("host_pauses"),
            "wall_s": meta.get("wall_s"), "load": load_average()}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--trajectory", default="paper")
    ap.add_argument("--stall-ms", type=float, default=0.0, help="SIGSTOP the PC this long")
    ap.add_argument("--stall-at-s", type=float, default=5.0,
                    help="... this long after its 'running' line (paper: into the track)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--keep", type=Path, default=None, metavar="DIR",
                    help="keep the run folders in DIR (made; default: a temporary folder)")
    args = ap.parse_args(argv)
    print(f"{args.runs} x spm run --trajectory {args.trajectory}"
          + (f", SIGSTOP {args.stall_ms:g} ms at {args.stall_at_s:g} s" if args.stall_ms else "")
          + f"; load average {load_average()}", flush=True)
    done = 0
    with tempfile.TemporaryDirectory(prefix="spm-ride-") as tmp:
        root = Path(tmp) if args.keep is None else args.keep
        root.mkdir(parents=True, exist_ok=True)
        for i in range(args.runs):
            r = one_run(i, args, root)
            done += r["exit"] == 0
            print(json.dumps(r), flush=True)
    print(f"completed {done} of {args.runs}; load average {load_average()}", flush=True)
    return 0 if done == args.runs else 1


if __name__ == "__main__":
    sys.exit(main())
