"""Orphans: ``spm run`` killed (SIGKILL: no clean-up of its own) at random moments of its
DSP's start-up; every DSP must be gone within 2 s, its segment and lock with it.

Each trial starts ``spm run`` on its own instance, waits for "starting the DSP process",
then a random delay in [0, window] (default: the first trial's time from that line to "DSP
ready", plus half a second so that some kills land on a serving DSP), kills the launcher
and times how long every process of its tree takes to end. Prints one line a trial and the
figures: orphans (a process alive after ``--limit-s``), the slowest end, what was left in
/dev/shm. Target (issue 17): 0 orphans in 20 kills, each gone within 2 s. Exit 1 on an
orphan or a leftover. Survivors are killed by PID and their segment reaped at the end.

    .venv/bin/python scripts/check_orphans.py [--kills 20] [--window-s S] [--limit-s 2]
        [--target launcher|dsp|both] [--after 'running ptp']

``--target dsp --after 'running ptp' --window-s 2``: the DSP killed mid-run (spm run must
exit 1 and reap its segment); ``--target both``: the segment is left for the next start to
reap (counted as left: that case's figure, not a failure of the launcher's).
"""

from __future__ import annotations

import argparse
import os
import random
import select
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from shared.dpram import SHM_DIR, reap  # noqa: E402

_START_S = 300.0        # the launcher's imports and the DSP's start on a loaded machine
_WATCH_S = 30.0         # how long an orphan is watched before it is killed


@dataclass
class Trial:
    delay_s: float                   # after "starting the DSP process"
    tree: list[int] = field(default_factory=list)    # the launcher's descendants at the kill
    dsp_seen: bool = False           # a dsp_node process was among them
    ready: bool = False              # the DSP had said ready
    gone_s: float = 0.0              # the slowest descendant's end after the kill
    survivors: list[int] = field(default_factory=list)
    shm_left: list[str] = field(default_factory=list)
    exit_code: int | None = None     # the launcher's (-9: killed)
    serving: bool = False            # at the kill, the DSP was ready and not stopping


def _alive(pid: int) -> bool:
    import psutil

    try:
        return psutil.Process(pid).status() != psutil.STATUS_ZOMBIE
    except psutil.Error:
        return False


def _descendants(pid: int) -> list:
    import psutil

    try:
        return psutil.Process(pid).children(recursive=True)
    except psutil.Error:
        return []


def _cmdline(process) -> list[str]:
    try:
        return process.cmdline()
    except Exception:          # gone meanwhile
        return []


def kill_once(delay_s: float, folder: Path, instance: str, after: str = "starting the DSP",
              target: str = "launcher", child_first: bool = False) -> Trial:
    """One trial: ``target`` (the launcher ``spm run``, its DSP, or both) killed ``delay_s``
    after the run printed ``after`` (``child_first``: and then its first child process was
    seen, so that a kill "as the DSP starts" finds one: the line comes before the spawn,
    by up to a second on a loaded machine); what was left, and when (``gone_s``: every
    process of the tree ended, the launcher included)."""
    env = {**os.environ, "PYTHONPATH": str(REPO), "PYTHONUNBUFFERED": "1"}
    p = subprocess.Popen([sys.executable, "-m", "pc_host.cli", "run", "--trajectory",
                          "ptp:z=5mm,T=5", "--no-telemetry", "--out", str(folder),
                          "--set", f"dpram.instance='{instance}'"], cwd=REPO, env=env,
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    trial = Trial(delay_s)
    seen: set[int] = set()
    try:
        end = time.monotonic() + _START_S
        while time.monotonic() < end and p.poll() is None:
            line = p.stdout.readline()
            trial.ready |= "DSP ready" in line
            if after in line:
                break
        while child_first and time.monotonic() < end and p.poll() is None:
            children = _descendants(p.pid)
            if children:
                seen.update(c.pid for c in children)
                break
            time.sleep(0.001)
        kill_at = time.monotonic() + delay_s
        while time.monotonic() < kill_at and p.poll() is None:
            for c in _descendants(p.pid):
                seen.add(c.pid)
                trial.dsp_seen |= "dsp_node" in " ".join(_cmdline(c))
            if select.select([p.stdout], [], [], 0.01)[0]:
                trial.ready |= "DSP ready" in p.stdout.readline()
        children = _descendants(p.pid)
        seen.update(c.pid for c in children)
        trial.tree = sorted(seen)
        dsps = [c for c in children if "dsp_node" in " ".join(_cmdline(c))]
        try:        # a run that already ends (a refusal, a fault) is no mid-run trial
            log = (folder / "dsp.log").read_text()
            trial.serving = "ready" in log and "stopping" not in log
        except OSError:
            pass
        killed = time.monotonic()
        if target in ("dsp", "both"):
            for c in dsps:
                c.kill()
        if target in ("launcher", "both"):
            p.kill()
        trial.exit_code = p.wait(_START_S if target == "dsp" else _WATCH_S)   # its report
        seen.add(p.pid)
        watch_end = killed + _WATCH_S
        while any(_alive(pid) for pid in seen) and time.monotonic() < watch_end:
            time.sleep(0.01)
        trial.gone_s = time.monotonic() - killed if seen else 0.0
        trial.survivors = [pid for pid in seen if _alive(pid)]
    finally:
        if p.poll() is None:
            p.kill()
            p.wait(10)
        for pid in seen:
            if _alive(pid):
                os.kill(pid, signal.SIGKILL)          # this trial's own, by PID
        trial.shm_left = [n for n in os.listdir(SHM_DIR) if instance in n]
        if trial.shm_left:
            try:
                reap(instance, 0)
            except Exception as exc:
                print(f"  could not reap {instance}: {exc}", file=sys.stderr)
    return trial


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--kills", type=int, default=20)
    ap.add_argument("--window-s", type=float, default=None,
                    help="kill within this long after the DSP starts (default: measured)")
    ap.add_argument("--limit-s", type=float, default=2.0, help="each DSP gone within this")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--target", choices=("launcher", "dsp", "both"), default="launcher",
                    help="what is killed (default: the launcher, spm run)")
    ap.add_argument("--after", default="starting the DSP",
                    help="the run's line the delay counts from (e.g. 'running ptp': mid-run)")
    args = ap.parse_args()
    rng = random.Random(args.seed)
    print(f"load average {os.getloadavg()}", flush=True)
    window = args.window_s
    trials = []
    with tempfile.TemporaryDirectory(prefix="spm-orphans-") as tmp:
        if window is None:               # one run to "ready": the start-up's length
            t0 = time.monotonic()
            window = _measure_window(Path(tmp) / "calibrate", f"orph-{os.getpid()}-c")
            print(f"window {window:.2f} s (measured in {time.monotonic() - t0:.1f} s)")
        for n in range(args.kills):
            delay = rng.uniform(0.0, window)
            t = kill_once(delay, Path(tmp) / f"run{n}", f"orph-{os.getpid()}-{n}",
                          args.after, args.target)
            trials.append(t)
            print(f"kill {n + 1:2d} at {delay:6.2f} s: tree {len(t.tree)} (dsp "
                  f"{'yes' if t.dsp_seen else 'no '}, ready {'yes' if t.ready else 'no '}, "
                  f"serving {'yes' if t.serving else 'no '}), "
                  f"all gone in {t.gone_s:5.2f} s, launcher exit {t.exit_code}, "
                  f"survivors {t.survivors}, shm {t.shm_left}",
                  flush=True)
    orphans = sum(1 for t in trials if t.survivors or t.gone_s > args.limit_s)
    left = sum(1 for t in trials if t.shm_left)
    slowest = max((t.gone_s for t in trials), default=0.0)
    print(f"\n{len(trials)} kills ({sum(t.dsp_seen for t in trials)} with a DSP started, "
          f"{sum(t.ready for t in trials)} ready, {sum(t.serving for t in trials)} serving): "
          f"{orphans} not gone within "
          f"{args.limit_s} s, slowest {slowest:.2f} s, {left} with /dev/shm left; "
          f"load average {os.getloadavg()}")
    return 1 if orphans or left else 0


def _measure_window(folder: Path, instance: str) -> float:
    """Seconds from "starting the DSP process" to "DSP ready" of one run (then stopped by
    SIGINT), plus half a second."""
    env = {**os.environ, "PYTHONPATH": str(REPO), "PYTHONUNBUFFERED": "1"}
    p = subprocess.Popen([sys.executable, "-m", "pc_host.cli", "run", "--trajectory",
                          "ptp:z=5mm,T=5", "--no-telemetry", "--out", str(folder),
                          "--set", f"dpram.instance='{instance}'"], cwd=REPO, env=env,
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    started = None
    try:
        end = time.monotonic() + _START_S
        while time.monotonic() < end and p.poll() is None:
            line = p.stdout.readline()
            if "starting the DSP process" in line:
                started = time.monotonic()
            elif "DSP ready" in line and started is not None:
                return time.monotonic() - started + 0.5
        raise SystemExit(f"no 'DSP ready' within {_START_S} s")
    finally:
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
            try:
                p.wait(120)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


if __name__ == "__main__":
    sys.exit(main())
