"""The DSP trusts no word of the PC, measured on real processes (issue 17 parts 3 and 5).

``--corrupt N``: N trials of random bytes over the live segment of a RUNNING ``spm dsp``
(driven by an ``spm pc`` on a long move): the first half over the PC's blocks (its side
words, the dynamics mailbox, the FIFO head and slots), the second half over the whole
segment. Each trial prints the time from the write to PEER_CORRUPT in the DSP's fault word,
to STOPPING (the controlled stop), to the amplifiers off (IDLE or FAULT), to the DSP's exit,
its exit code, the PC's, whether either printed a traceback and whether the segment was
left. Target: N of N in PEER_CORRUPT and a controlled stop within 50 ms, the process exits.

``--pc-runs N``: N ``spm pc`` runs in a row on one ``spm dsp`` (alternating +-10 mm moves),
the DSP's telemetry read by a passive observer of the ring. Prints, over every RUNNING tick,
the setpoints tracked that were stamped before their run's ARM (another run's: target 0),
the largest |setpoint tick - tick|, the largest setpoint step a tick and the largest first-
setpoint distance from the measured legs, the DSP's count of setpoints refused as stale,
the observer's lost rows (0: the check saw every tick), the exit codes.

    PYTHONPATH=$PWD .venv/bin/python scripts/bench_peer_trust.py --corrupt 20
    PYTHONPATH=$PWD .venv/bin/python scripts/bench_peer_trust.py --pc-runs 20
"""

from __future__ import annotations

import argparse
import mmap
import os
import random
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from shared.config import load_config  # noqa: E402
from shared.dpram import Side, segment_path  # noqa: E402
from shared.dpram._map import FAULTS, FLAG_CRC32, SIDE, STATE, header_map, read_header  # noqa: E402
from shared.dpram._ring import RingReader  # noqa: E402
from shared.records import TELEMETRY  # noqa: E402
from shared.servo_states import Fault, ServoState  # noqa: E402

READY_S = 180.0          # a DSP's start (kernels from the cache, homing) on a loaded machine
RUN_S = 120.0            # one spm pc run, or reaching RUNNING
EXIT_S = 30.0            # from the write to the DSP's exit, at most
_PEER = int(Fault.PEER_CORRUPT)


PC_PRIORITY = 10         # spm pc at SCHED_FIFO where permitted (below the DSP's 20)


def _pc_priority() -> None:
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(PC_PRIORITY))
    except (PermissionError, AttributeError, OSError):
        pass                # the ordinary priority: more runs hold on a loaded machine


WATCH_PRIORITY = 15


def _watch_priority(priority: int) -> None:
    try:
        if priority:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        else:
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    except (PermissionError, AttributeError, OSError):
        pass


def spm(args: list[str], log: Path) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(REPO), "PYTHONUNBUFFERED": "1"}
    with open(log, "w") as f:
        return subprocess.Popen([sys.executable, "-m", "pc_host.cli", *args], cwd=REPO,
                                env=env, stdout=f, stderr=subprocess.STDOUT,
                                preexec_fn=_pc_priority if args[0] == "pc" else None)


# Settings of both processes (--set to change): margins a loaded, shared machine needs for a
# run to get going at all (a watchdog that does not bite, a model age limit that rides
# through the PC's stalls, a DSP that waits for the next PC); the DSP at SCHED_FIFO where
# permitted, spm pc at PC_PRIORITY. (A longer look-ahead makes the pre-fill slower than the
# ticks under load: its first setpoints are then stale at RUN, refused, and the run refused
# for its start.)
SETS = ["hal.watchdog.timeout_s=0.2", "supervisor.model_max_age_s=1.0",
        "supervisor.orphan_timeout_s=8"]


def sets(instance: str) -> list[str]:
    return [x for o in [*SETS, f'dpram.instance="{instance}"'] for x in ("--set", o)]


def start_dsp(instance: str, log: Path) -> subprocess.Popen:
    dsp = spm(["dsp", "--no-mlock", "--floor-s", "0", *sets(instance)], log)
    try:
        end = time.monotonic() + READY_S
        while time.monotonic() < end and dsp.poll() is None:
            if "ready" in log.read_text():
                return dsp
            time.sleep(0.05)
        raise SystemExit(f"spm dsp not ready within {READY_S:g} s: {log.read_text()[-2000:]}")
    except BaseException:
        stop(dsp)
        raise


def stop(p: subprocess.Popen | None, timeout_s: float = 20.0) -> int | None:
    """SIGINT, then SIGKILL after ``timeout_s``: this script's own child, by its handle."""
    if p is None:
        return None
    if p.poll() is None:
        p.send_signal(signal.SIGINT)
        try:
            p.wait(timeout_s)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(10)
    return p.returncode


class Segment:
    """The live segment mapped read-write (kept after its creator unlinks it)."""

    def __init__(self, instance: str):
        fd = os.open(segment_path(instance), os.O_RDWR)
        try:
            self.mm = mmap.mmap(fd, os.fstat(fd).st_size)
        finally:
            os.close(fd)
        self.buf = memoryview(self.mm)
        h = read_header(self.buf)
        self.map = m = header_map(h)
        self.checksum = bool(int(h["flags"]) & FLAG_CRC32)
        at = m.sides[Side.DSP]
        self.dsp = self.buf[at:at + SIDE.itemsize].cast("q")

    def pc_blocks(self) -> list[tuple[int, int]]:
        m = self.map
        return [(m.sides[Side.PC], m.sides[Side.PC] + SIDE.itemsize), (m.dynamics, m.feedback),
                (m.fifo_head, m.fifo_tail), (m.fifo_slots, m.telemetry_count)]

    def ring(self) -> RingReader:
        m = self.map
        return RingReader(self.buf, m.telemetry_count, m.telemetry_slots,
                          m.telemetry_slot_bytes, m.telemetry_capacity, TELEMETRY,
                          self.checksum, 8)


def wait_state(seg: Segment, dsp: subprocess.Popen, state: int, timeout_s: float) -> bool:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end and dsp.poll() is None:
        if seg.dsp[STATE] == state:
            return True
        time.sleep(0.01)
    return False


def corrupt_trial(i: int, whole: bool, work: Path) -> dict:
    instance = f"bench-trust-{os.getpid()}-{i}"
    dlog, plog = work / f"dsp{i}.log", work / f"pc{i}.log"
    dsp = start_dsp(instance, dlog)
    pc = None
    try:
        seg = Segment(instance)
        pc = spm(["pc", "--no-telemetry", "--trajectory", "ptp:x=20mm,T=20", *sets(instance)],
                 plog)
        if not wait_state(seg, dsp, int(ServoState.RUNNING), RUN_S):
            return {"trial": i, "setup": "never RUNNING: " + plog.read_text()[-300:]}
        time.sleep(0.3)
        if seg.dsp[STATE] != ServoState.RUNNING:
            return {"trial": i, "setup": "left RUNNING: " + plog.read_text()[-300:]}
        rnd = random.Random(i)
        ranges = [(0, seg.map.segment_bytes)] if whole else seg.pc_blocks()
        # The watch at SCHED_FIFO (between the PC's and the DSP's) for its figures to be the
        # DSP's, not this process's wake-ups on a loaded machine.
        _watch_priority(WATCH_PRIORITY)
        garbage = None      # the DSP's state and fault words as written here (whole)
        for lo, hi in ranges:
            data = rnd.randbytes(hi - lo)
            seg.buf[lo:hi] = data
            if whole:
                at = seg.map.sides[Side.DSP]
                words = np.frombuffer(data[at:at + SIDE.itemsize], np.int64)
                garbage = (int(words[STATE]), int(words[FAULTS]))
        t0 = time.perf_counter_ns()
        detect = stopping = off = None
        end = t0 + int(EXIT_S * 1e9)
        while time.perf_counter_ns() < end:
            now = time.perf_counter_ns()
            state, faults = seg.dsp[STATE], seg.dsp[FAULTS]
            if (state, faults) != garbage:          # the DSP's own, not the bytes written
                if detect is None and faults & _PEER:
                    detect = now
                if stopping is None and state == ServoState.STOPPING:
                    stopping = now
                if off is None and detect is not None and state in (ServoState.IDLE,
                                                                    ServoState.FAULT):
                    off = now
            if dsp.poll() is not None:
                break
            time.sleep(0.0002)
        exited = time.perf_counter_ns() if dsp.poll() is not None else None
        _watch_priority(0)
        pc_rc = stop(pc, EXIT_S)
        dsp_rc = stop(dsp)
        texts = dlog.read_text() + plog.read_text()
        left = os.path.exists(segment_path(instance))
        seg.dsp.release()
        seg.buf.release()
        seg.mm.close()
    finally:
        _watch_priority(0)
        stop(pc)
        stop(dsp)

    def ms(t):
        return None if t is None else (t - t0) / 1e6
    return {"trial": i, "whole": whole, "detect_ms": ms(detect), "stopping_ms": ms(stopping),
            "off_ms": ms(off), "exit_ms": ms(exited), "dsp_rc": dsp_rc, "pc_rc": pc_rc,
            "traceback": "Traceback" in texts, "left": left,
            "named": "PEER_CORRUPT:" in dlog.read_text()}


def _fmt(v) -> str:
    return "-" if v is None else f"{v:7.1f}"


def _row(r: dict) -> str:
    return (f"{r['trial']:5d}  {'whole' if r['whole'] else 'pc   '}  {_fmt(r['detect_ms']):>15}"
            f"  {_fmt(r['stopping_ms']):>11}  {_fmt(r['off_ms']):>13}  {_fmt(r['exit_ms']):>7}"
            f"  {r['dsp_rc']!s:>6}  {r['pc_rc']!s:>5}  {r['traceback']!s:>9}  {r['left']}")


def run_corrupt(n: int, work: Path) -> int:
    print("trial  bytes  PEER_CORRUPT ms  STOPPING ms  drives off ms  exit ms  dsp rc  pc rc  "
          "traceback  left", flush=True)
    rows = []
    for i in range(n):
        # A trial whose run did not get going (a watchdog bite of the loaded machine before
        # the write) is not a trial of the corruption: retried, at most twice, and counted.
        for attempt in range(3):
            r = corrupt_trial(100 * attempt + i, i >= n // 2, work)
            if "setup" not in r:
                break
            print(f"trial {i}: not started ({r['setup'].splitlines()[-1]}); again",
                  flush=True)
        rows.append(r)
        if "setup" not in r:
            print(_row(r), flush=True)
    rows = [r for r in rows if "setup" not in r]
    good = [r for r in rows if r["detect_ms"] is not None and r["detect_ms"] <= 50
            and r["stopping_ms"] is not None and r["exit_ms"] is not None and r["dsp_rc"] == 1
            and not r["traceback"] and not r["left"] and r["named"]]
    det = [r["detect_ms"] for r in rows if r["detect_ms"] is not None]
    ext = [r["exit_ms"] for r in rows if r["exit_ms"] is not None]
    print(f"{len(good)} of {len(rows)} trials ({n - len(rows)} never RUNNING in 3 attempts): "
          "PEER_CORRUPT within 50 ms, a controlled stop (STOPPING), exit 1 naming it, no "
          "traceback, nothing left")
    if det:
        print(f"PEER_CORRUPT after {min(det):.1f}..{max(det):.1f} ms (median "
              f"{float(np.median(det)):.1f}); exit after {min(ext):.0f}..{max(ext):.0f} ms")
    return 0 if len(good) == len(rows) == n else 1


def run_pc_runs(n: int, work: Path) -> int:
    instance = f"bench-runs-{os.getpid()}"
    config = load_config(overrides=SETS)
    dlog = work / "dsp.log"
    dsp = start_dsp(instance, dlog)
    rcs, chunks = [], []
    batch = np.zeros(1024, TELEMETRY)
    try:
        seg = Segment(instance)
        ring = seg.ring()

        def drain():
            while (k := ring.drain(batch)) > 0:
                chunks.append(batch[:k].copy())

        for i in range(n):
            traj = f"ptp:{'x' if i % 2 == 0 else 'y'}={10 if i % 4 < 2 else -10}mm,T=0.3"
            pc = spm(["pc", "--no-telemetry", "--trajectory", traj, *sets(instance)],
                     work / f"pc{i}.log")
            end = time.monotonic() + RUN_S
            while pc.poll() is None and time.monotonic() < end:
                drain()
                time.sleep(0.05)
            rcs.append(stop(pc))
            drain()
            if rcs[-1]:
                print(f"run {i}: exit {rcs[-1]}: "
                      f"{(work / f'pc{i}.log').read_text().strip().splitlines()[-1]}", flush=True)
        lost = ring.lost
        ring = None
        seg.dsp.release()
        seg.buf.release()
        seg.mm.close()
    finally:
        dsp_rc = stop(dsp)
    rows = np.concatenate(chunks)
    fb, st, sp = rows["feedback"], rows["status"], rows["setpoint"]
    state = fb["state"]
    # Each run: from its first ARMED tick after IDLE; its setpoints are stamped after that.
    armed_at = np.full(rows.size, -1)
    arm = -1
    for j in range(rows.size):
        if state[j] == ServoState.ARMED and (j == 0 or state[j - 1] == ServoState.IDLE):
            arm = int(fb["tick"][j])
        armed_at[j] = arm
    running = state == ServoState.RUNNING
    other = int((running & (st["setpoint_tick"] < armed_at)).sum())
    off_by = np.abs(st["setpoint_tick"] - fb["tick"])[running]
    both = running[1:] & running[:-1]
    steps = np.abs(np.diff(sp["l_d_m"], axis=0)).max(axis=1)[both]
    first = running[1:] & ~running[:-1]
    dist = np.abs(sp["l_d_m"][1:] - fb["l_m"][1:]).max(axis=1)[first]
    refused = re.findall(r"setpoints: (\d+) refused as stamped", dlog.read_text())
    print(f"{n} spm pc runs on one spm dsp (pid {dsp.pid}): exit codes {rcs}, spm dsp {dsp_rc}")
    print(f"RUNNING ticks {int(running.sum())} in {int(first.sum())} runs; setpoints tracked "
          f"of another run (stamped before its ARM): {other}; |setpoint tick - tick| max "
          f"{int(off_by.max()) if off_by.size else 0}")
    print(f"largest setpoint step a tick {steps.max() * 1e3 if steps.size else 0:.4f} mm; first"
          f" setpoint of a run <= {dist.max() * 1e3 if dist.size else 0:.4f} mm from the legs "
          f"(start_tolerance_m {config.supervisor.start_tolerance_m:g} m)")
    print(f"the DSP refused {refused[-1] if refused else '?'} setpoints as stamped for a past "
          f"tick; the observer lost {lost} telemetry rows")
    ok = other == 0 and lost == 0 and all(rc == 0 for rc in rcs)
    return 0 if ok else 1


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--corrupt", type=int, default=0, metavar="N")
    ap.add_argument("--pc-runs", type=int, default=0, metavar="N")
    ap.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                    help=f"a setting of both processes' (default {' '.join(SETS)})")
    args = ap.parse_args()
    if args.set:
        SETS[:] = args.set
    print(f"spm dsp, spm pc --set {' '.join(SETS)}", flush=True)
    code = 0
    with tempfile.TemporaryDirectory(prefix="spm-trust-") as tmp:
        if args.corrupt:
            code |= run_corrupt(args.corrupt, Path(tmp))
        if args.pc_runs:
            code |= run_pc_runs(args.pc_runs, Path(tmp))
    print("load average (1, 5, 15 min): %.2f %.2f %.2f" % os.getloadavg())
    return code


if __name__ == "__main__":
    sys.exit(main())
