"""Cold start of ``spm run``: a fresh clone of this checkout's HEAD (no numba cache, no .pyc),
the time from ``spm run`` to its first tick, then a Ctrl-C and the time to exit.

Prints each line of the run with its time since the start, then the figures: the first
"compiling kernels" line (the first run must not be silent), "DSP ready", the run's "running
TRAJ: ticks ..." line (its first tick), the exit after SIGINT and what was left
(processes of the run, /dev/shm entries of its instance). Target (issue 17): first tick
<= 30 s on a cold checkout. ``--interrupt-s S``: SIGINT S seconds after the start instead
(Ctrl-C during the cold start: exit within 2 s, nothing left). The machine's load average
is printed beside: the compile is CPU-bound, a loaded machine stretches it; the CPU seconds
of every process of the start up to the first tick are the figure to compare.

    .venv/bin/python scripts/bench_cold_start.py [--interrupt-s S] [--keep DIR]
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
_LIMIT_S = 1800.0       # the whole cold run, compile included, on a loaded machine
_EXIT_S = 30.0          # after the SIGINT


def clone(into: Path) -> str:
    """A fresh clone of HEAD (committed work only) in ``into``; the commit."""
    head = subprocess.run(["git", "-C", str(REPO), "rev-parse", "HEAD"], check=True,
                          capture_output=True, text=True).stdout.strip()
    subprocess.run(["git", "clone", "-q", "--no-checkout", str(REPO), str(into)], check=True)
    subprocess.run(["git", "-C", str(into), "checkout", "-q", head], check=True)
    return head


def descendants(pid: int) -> list[int]:
    import psutil

    try:
        return [c.pid for c in psutil.Process(pid).children(recursive=True)]
    except psutil.Error:
        return []


def tree_cpu_s(pid: int) -> float:
    """CPU seconds (user + system) of ``pid``, its live descendants and the children they
    reaped (the warm-up compile, ended by the first tick): the compile's cost, which a
    loaded machine does not stretch as it stretches the wall time."""
    import psutil

    total = 0.0
    for q in [pid, *descendants(pid)]:
        try:
            t = psutil.Process(q).cpu_times()
        except psutil.Error:
            continue
        total += t.user + t.system + t.children_user + t.children_system
    return total


def alive(pid: int) -> bool:
    """Whether ``pid`` runs (a zombie does not)."""
    import psutil

    try:
        return psutil.Process(pid).status() != psutil.STATUS_ZOMBIE
    except psutil.Error:
        return False


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--interrupt-s", type=float, default=None,
                    help="SIGINT this long after the start (default: at the first tick)")
    ap.add_argument("--keep", metavar="DIR", default=None,
                    help="clone into DIR and keep it (default: a temporary folder)")
    args = ap.parse_args()
    where = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="spm-cold-"))
    checkout = where / "checkout"
    try:
        commit = clone(checkout)
        instance = f"cold-{os.getpid()}"
        env = {**os.environ, "PYTHONPATH": str(checkout), "PYTHONUNBUFFERED": "1"}
        env.pop("NUMBA_CACHE_DIR", None)          # numba's in-tree cache of the clone
        argv = [sys.executable, "-m", "pc_host.cli", "run", "--trajectory", "paper-smooth",
                "--no-telemetry", "--out", str(where / "run"),
                "--set", f"dpram.instance={instance}"]
        print(f"commit {commit[:12]}, load average {os.getloadavg()}", flush=True)
        t0 = time.monotonic()
        p = subprocess.Popen(argv, cwd=checkout, env=env, stdout=subprocess.PIPE,
                             stderr=subprocess.STDOUT, text=True)
        marks: dict[str, float] = {}
        seen: set[int] = set()
        cpu_first_tick = None

        def watch() -> None:          # the run's processes, to check none is left
            while p.poll() is None:
                seen.update(descendants(p.pid))
                time.sleep(0.1)

        threading.Thread(target=watch, daemon=True).start()
        limit = threading.Timer(_LIMIT_S, p.kill)       # the run is bounded however it goes
        limit.daemon = True
        limit.start()
        if args.interrupt_s is not None:
            threading.Timer(args.interrupt_s, lambda: (
                marks.setdefault("SIGINT sent", time.monotonic() - t0),
                p.send_signal(signal.SIGINT))).start()
        try:
            for line in p.stdout:
                t = time.monotonic() - t0
                print(f"{t:7.2f} {line}", end="", flush=True)
                for word, mark in (("compiling kernels", "first 'compiling kernels'"),
                                   ("starting the DSP", "DSP started"),
                                   ("DSP ready", "DSP ready"),
                                   ("running ", "first tick (the run starts)")):
                    if word in line and mark not in marks:
                        marks[mark] = t
                        if word == "running ":
                            cpu_first_tick = tree_cpu_s(p.pid)
                        if word == "running " and args.interrupt_s is None:
                            marks["SIGINT sent"] = t
                            p.send_signal(signal.SIGINT)
            code = p.wait(_EXIT_S)
        finally:
            limit.cancel()
            if p.poll() is None:
                p.kill()
                p.wait()
        marks["exit"] = time.monotonic() - t0
        time.sleep(2.0)
        left = [pid for pid in seen if alive(pid)]
        shm = [n for n in os.listdir("/dev/shm") if instance in n]
        print(f"\ncold spm run ({commit[:12]}), load average now {os.getloadavg()}")
        for mark, t in marks.items():
            print(f"  {mark:<28} {t:7.2f} s")
        if "SIGINT sent" in marks:
            print(f"  {'exit after the SIGINT':<28} {marks['exit'] - marks['SIGINT sent']:7.2f} s")
        cpu = resource.getrusage(resource.RUSAGE_CHILDREN)      # the run's tree, reaped
        if cpu_first_tick is not None:
            print(f"  CPU up to the first tick    {cpu_first_tick:7.2f} s (user + system of "
                  "every process of the start: the compile's cost, which load stretches less)")
        print(f"  CPU of the run's processes  {cpu.ru_utime + cpu.ru_stime:7.2f} s "
              "(user + system, the stop and report included)")
        print(f"  exit code {code}; processes left {left}; /dev/shm left {shm}")
        return 0 if not left and not shm else 1
    finally:
        if not args.keep:
            shutil.rmtree(where, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
