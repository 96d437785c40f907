"""The fault suite's real-time rows (issue 17): ``spm dsp`` and ``spm pc`` as two processes on
the simulated board, a fault done to one of them mid-track, the DSP's every tick read by a
passive observer of the telemetry ring; one line of figures a scenario.

Scenarios (``--only`` a comma list; default all):

- ``pc-stall-50``, ``pc-stall-200``, ``pc-stall-1000``: SIGSTOP of ``spm pc`` for that many
  ms, then SIGCONT;
- ``dsp-stall-20``, ``dsp-stall-60``, ``dsp-stall-200``: SIGSTOP of ``spm dsp`` (the board
  stands still with it: its watchdog counts the gap when it runs again);
- ``pc-killed``, ``dsp-killed``, ``both-killed``: SIGKILL of one or both (``both-killed``
  then starts one more ``spm dsp`` on the instance: does it recover what was left?);
- ``second-dsp``: a second ``spm dsp`` on the instance of a serving one;
- ``segments``: ``spm dsp`` and ``spm pc`` on a stale, a corrupt, another version's and
  another user's segment (the last as root only);
- ``board``: the simulated board's own faults (encoder jump and freeze, amplifier, DAC
  stuck at 0 V and 10 V) in ``spm sim --trajectory paper-smooth`` at 5 s of plant time
  (lock-step: deterministic, whatever the load).

Per run scenario: **detect**, from the act to the first fault bit the DSP had not before
(warnings too; named); **hold/stop**, to HOLD or STOPPING; **drives off**, to IDLE or FAULT
(the amplifiers off, brakes on); **du**, the largest change of a leg's force in one tick
from the act on while the drives are on (``track`` the same over the 0.5 s before the act);
**dev**, the largest |true leg length - the setpoint the DSP tracked| of a leg from the act
to the drives off or the end (``track``: before), and **drift**, how far the true platform
moved (translation) after the drives went off; **ramp**, the first stop's ramp to its target
at rest, and **past**, how far a true leg then went past that stop point beyond the lead it
had over its setpoint at the stop; the exit codes of both and when each ended;
what was left (/dev/shm entries of the instance, a process alive at the end of its bound);
the load average. Figures are the DSP's ticks' own times (CLOCK_MONOTONIC, as the act's).

The act lands ``--at-s`` after the DSP's first RUNNING tick of ``--trajectory`` (default the
paper's, 2 s in). Other processes, other rows of the table:
``scripts/check_orphans.py`` (``spm run`` killed), ``scripts/bench_peer_trust.py`` (a
corrupted live segment, twenty runs on one DSP), ``spm sim`` (the board's own faults).

    PYTHONPATH=$PWD .venv/bin/python scripts/fault_suite.py [--only pc-stall-200,dsp-killed]
        [--trajectory paper] [--at-s 2] [--attempts 3] [--set KEY=VALUE ...] [--json]
        [--keep DIR]

Exit 0 when every scenario ran (whatever its figures; a scenario that never got RUNNING is
said and counts as not run: exit 1).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import load_average  # noqa: E402 - scripts/_timing.py
from bench_peer_trust import REPO, Segment, spm, stop  # noqa: E402 - the processes' rig

from shared.clock import now_ns  # noqa: E402
from shared.config import load_config  # noqa: E402
from shared.dpram import SHM_DIR, Dpram, Side, reap, segment_path  # noqa: E402
from shared.dpram._map import HEADER, MAP_VERSION, STATE, header_crc  # noqa: E402
from shared.dpram._segment import side_words  # noqa: E402
from shared.instance_lock import reap_lock  # noqa: E402
from shared.records import TELEMETRY  # noqa: E402
from shared.servo_states import ServoState, fault_names  # noqa: E402

READY_S = 240.0          # a DSP's start (kernels from the cache, homing) on a loaded machine
RUNNING_S = 120.0        # spm pc's start and approach, to the first RUNNING tick
EXIT_S = 60.0            # the act to a process's end (the paper's rest, a stop, a report)
_DRIVEN = (ServoState.ARMED, ServoState.RUNNING, ServoState.HOLD, ServoState.STOPPING)
_OFF = (ServoState.IDLE, ServoState.FAULT)

WINDOW_S = 0.5           # a stall's figures: this long after its end (a HOLD resumed)
# Where the scenario is not the board's watchdog, it is as long as the heartbeat timeout (as
# tests/pc_host/host/test_two_processes.py has it): this VM loses both vCPUs for ~100 ms at a
# time, past the default 50 ms, and the run would end on BOARD_WATCHDOG, not on the act.
WIDE_WATCHDOG = ["hal.watchdog.timeout_s=1.0"]
# A DSP stall is the DSP's alone: the host's steal that may fall in it is not to excuse it
# (docs/servo.md, "Host pauses": else a 60 ms SIGSTOP with a 100 ms steal beside it rides
# through as a pause, the watchdog never bites).
DSP_STALL = ["hal.pause_on_steal=false"]
STALLS = {"pc-stall-50": ("pc", 0.05), "pc-stall-200": ("pc", 0.2),
          "pc-stall-1000": ("pc", 1.0), "dsp-stall-20": ("dsp", 0.02),
          "dsp-stall-60": ("dsp", 0.06), "dsp-stall-200": ("dsp", 0.2)}
KILLS = {"pc-killed": ("pc",), "dsp-killed": ("dsp",), "both-killed": ("pc", "dsp")}
SCENARIOS = [*STALLS, *KILLS, "second-dsp", "segments", "board"]


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def _left(instance: str) -> list[str]:
    return sorted(n for n in os.listdir(SHM_DIR) if instance in n)


def _sets(instance: str, extra: list[str]) -> list[str]:
    return [x for o in [f'dpram.instance="{instance}"', *extra] for x in ("--set", o)]


def _start_dsp(instance: str, log: Path, extra: list[str]) -> subprocess.Popen:
    """``spm dsp`` on ``instance`` (its real-time priority where permitted, as spm run starts
    it), returned once it said ready."""
    dsp = spm(["dsp", "--no-mlock", "--floor-s", "0", *_sets(instance, extra)], log)
    end = time.monotonic() + READY_S
    while time.monotonic() < end and dsp.poll() is None:
        if "ready" in log.read_text():
            return dsp
        time.sleep(0.05)
    stop(dsp)
    raise RuntimeError(f"spm dsp not ready within {READY_S:g} s: {log.read_text()[-500:]}")


@dataclass
class Row:
    """One scenario's figures (ms from the act; None: did not happen)."""

    scenario: str
    ran: bool = False
    note: str = ""
    speed_mps: float | None = None       # the fastest leg setpoint at the act
    detect_ms: float | None = None
    detected: str = ""                   # the new fault bits, named
    latched: str = ""                    # the bits already latched before the act, named
    hold_ms: float | None = None         # HOLD or STOPPING
    off_ms: float | None = None          # IDLE or FAULT
    du_n: float | None = None
    du_at_ms: float | None = None        # the tick of that change
    track_du_n: float | None = None
    dev_mm: float | None = None
    track_dev_mm: float | None = None
    drift_mm: float | None = None
    ramp_ms: float | None = None         # the first stop's ramp, to its target at rest
    past_mm: float | None = None         # the true legs past its stop point, beyond their lead
    states: list = field(default_factory=list)   # (ms, state, faults) at each change after
    dsp_rc: int | None = None
    dsp_end_ms: float | None = None
    pc_rc: int | None = None
    pc_end_ms: float | None = None
    lost_rows: int = 0
    left: list = field(default_factory=list)
    alive: list = field(default_factory=list)
    traceback: bool = False
    said: str = ""                       # the line a process said of it
    outcome: str = ""                    # spm pc's last word: "done ..." or "spm pc: ..."
    pose_mm: float | None = None         # board faults: the true pose's move from the act
    pose_deg: float | None = None
    off_step_n: float | None = None      # the drives' last force (to 0 at the off: the brakes')
    load: str = ""


def figures(row: Row, rows: np.ndarray, t0: int, window_ns: int | None = None) -> None:
    """Fill ``row``'s motion figures from the DSP's telemetry ``rows`` around the act ``t0``,
    over ``window_ns`` after it (None: to the end)."""
    fb, sp = rows["feedback"], rows["setpoint"]
    t, state, faults = fb["t_ns"], fb["state"], fb["faults"].astype(np.int64)
    before = t < t0
    after = (t >= t0) & (t < t0 + window_ns if window_ns is not None else True)
    if not before.any():
        row.note += " no tick before the act;"
        return
    last = int(np.flatnonzero(before)[-1])
    row.speed_mps = float(np.abs(sp["l_dot_d_mps"][last]).max())
    if not after.any():
        row.note += " no tick after the act;"
    ms = (t - t0) / 1e6
    row.latched = ",".join(fault_names(int(faults[last])))
    new = faults & ~faults[last]
    ix = np.flatnonzero(after & (new != 0))
    if ix.size:
        row.detect_ms, row.detected = float(ms[ix[0]]), ",".join(fault_names(int(new[ix[0]])))
    ix = np.flatnonzero(after & np.isin(state, (ServoState.HOLD, ServoState.STOPPING)))
    row.hold_ms = float(ms[ix[0]]) if ix.size else None
    ix = np.flatnonzero(after & np.isin(state, _OFF))
    off = int(ix[0]) if ix.size else rows.size
    row.off_ms = float(ms[off]) if ix.size else None
    driven = np.isin(state, _DRIVEN)
    du = np.abs(np.diff(fb["u_n"], axis=0)).max(axis=1)
    both = driven[1:] & driven[:-1]
    recent = before & (t >= t0 - 500_000_000)
    pre = both & recent[1:]
    post = both & after[1:]
    post[off:] = False
    row.track_du_n = float(du[pre].max()) if pre.any() else None
    if post.any():
        k = int(np.flatnonzero(post)[np.argmax(du[post])])
        row.du_n, row.du_at_ms = float(du[k]), float(ms[k + 1])
    truth = rows["truth_valid"] == 1
    dev = np.abs(rows["true_l_m"] - sp["l_d_m"]).max(axis=1) * 1e3
    tracked = truth & driven & (rows["status"]["setpoint_tick"] >= 0)
    pre, post = tracked & recent, tracked & after
    post[off:] = False
    row.track_dev_mm = float(dev[pre].max()) if pre.any() else None
    row.dev_mm = float(dev[post].max()) if post.any() else None
    _ramp(row, rows, after, ms)
    if off < rows.size and truth[off]:
        p = rows["true_pose_m_rad"][off:, :3][truth[off:]]
        row.drift_mm = float(np.linalg.norm(p - p[0], axis=1).max() * 1e3)
    prev = (int(state[last]), int(faults[last]))
    for k in np.flatnonzero(after):
        now = (int(state[k]), int(faults[k]))
        if now != prev and len(row.states) < 12:
            row.states.append((round(float(ms[k]), 1), ServoState(now[0]).name,
                               ",".join(fault_names(now[1]))))
        prev = now


def _ramp(row: Row, rows: np.ndarray, after: np.ndarray, ms: np.ndarray) -> None:
    """The first HOLD or STOPPING entered from RUNNING after the act: ``ramp_ms``, its ramp
    to the tick where the target is at rest (setpoint rate and acceleration 0), and
    ``past_mm``, how far a true leg went past that stop point in the way it moved while the
    stop held, beyond the lead it had over its setpoint at the stop (the tracking's own error
    is not the ramp's overshoot); None when no ramp reached rest in the rows."""
    fb, sp = rows["feedback"], rows["setpoint"]
    stopping = np.isin(fb["state"], (ServoState.HOLD, ServoState.STOPPING))
    entered = np.flatnonzero(stopping[1:] & (fb["state"][:-1] == ServoState.RUNNING)
                             & after[1:]) + 1
    if not entered.size:
        return
    a = int(entered[0])
    span = a + int(np.argmin(stopping[a:])) if not stopping[a:].all() else rows.size
    moving = sp["l_dot_d_mps"][a:span].any(axis=1) | sp["l_dd_d_mps2"][a:span].any(axis=1)
    if moving.all():
        return
    rest = a + int(np.argmin(moving))
    row.ramp_ms = float(ms[rest] - ms[a - 1])
    held = rows["truth_valid"][rest:span] == 1
    if held.any():
        way = np.sign(sp["l_dot_d_mps"][a - 1])
        past = (way * (rows["true_l_m"][rest:span][held] - sp["l_d_m"][rest])).max(axis=0)
        lead = np.maximum(0.0, way * (rows["true_l_m"][a - 1] - sp["l_d_m"][a - 1]))
        row.past_mm = float((past - lead).max() * 1e3)


def live(name: str, args, work: Path) -> Row:
    """A stall or a kill of ``name`` mid-track; see the module's docstring."""
    row = Row(name)
    instance = f"fsuite-{os.getpid()}-{name}"
    dlog, plog = work / f"{name}-dsp.log", work / f"{name}-pc.log"
    extra = (DSP_STALL if name.startswith("dsp-stall") else WIDE_WATCHDOG) + list(args.set)
    row.note = f" --set {' '.join(extra)};" if extra else ""
    dsp = pc = nxt = None
    chunks: list[np.ndarray] = []
    batch = np.zeros(1024, TELEMETRY)
    seg = ring = None
    try:
        dsp = _start_dsp(instance, dlog, extra)
        seg = Segment(instance)
        ring = seg.ring()

        def drain():
            while (k := ring.drain(batch)) > 0:
                chunks.append(batch[:k].copy())

        pc = spm(["pc", "--no-telemetry", "--trajectory", args.trajectory,
                  *_sets(instance, extra)], plog)
        end = time.monotonic() + RUNNING_S
        first = None
        while first is None and time.monotonic() < end and pc.poll() is None:
            drain()
            for c in chunks[-4:]:
                hit = np.flatnonzero(c["feedback"]["state"] == ServoState.RUNNING)
                if hit.size:
                    first = int(c["feedback"]["t_ns"][hit[0]])
                    break
            time.sleep(0.01)
        if first is None:
            row.note += " never RUNNING: " + (plog.read_text().strip().splitlines() or [""])[-1]
            return row
        # At --at-s, or the first RUNNING tick after it (a HOLD of the loaded machine's own
        # being resumed meanwhile), within a second.
        while (now_ns() < first + int(args.at_s * 1e9) or seg.dsp[STATE] != ServoState.RUNNING
               ) and pc.poll() is None and now_ns() < first + int((args.at_s + 1) * 1e9):
            drain()
            time.sleep(0.001)
        if pc.poll() is not None or seg.dsp[STATE] != ServoState.RUNNING:
            row.note += (" not RUNNING at the act: state "
                        f"{ServoState(int(seg.dsp[STATE])).name}; the PC: "
                        + " | ".join(plog.read_text().strip().splitlines()[-3:]))
            return row
        row.ran = True
        t0 = now_ns()
        if name in STALLS:
            who, stall_s = STALLS[name]
            p = pc if who == "pc" else dsp
            os.kill(p.pid, signal.SIGSTOP)
            time.sleep(stall_s)
            os.kill(p.pid, signal.SIGCONT)
        else:
            for who in KILLS[name]:
                (pc if who == "pc" else dsp).kill()
        # Both ends watched until each ended, within its bound: the PC (its run's rest and
        # report), the DSP (a lost PC: heartbeat timeout, stop, orphan timeout).
        cfg = load_config(overrides=extra)
        dsp_bound = (cfg.dpram.heartbeat_timeout_s + cfg.supervisor.pc_lost_stop_s
                     + cfg.supervisor.stop_timeout_s + cfg.supervisor.orphan_timeout_s + 10)
        end = time.monotonic() + EXIT_S
        dsp_end = time.monotonic() + (dsp_bound if name == "pc-killed" else 0)
        while time.monotonic() < end:
            drain()
            now = (now_ns() - t0) / 1e6
            if row.pc_end_ms is None and pc.poll() is not None:
                row.pc_end_ms = now
            if row.dsp_end_ms is None and dsp.poll() is not None:
                row.dsp_end_ms = now
            if row.pc_end_ms is not None and (row.dsp_end_ms is not None
                                              or time.monotonic() > dsp_end):
                break
            time.sleep(0.01)
        drain()
        row.lost_rows = ring.lost
        row.alive = [n for n, p in (("pc", pc), ("dsp", dsp)) if p.poll() is None
                     and (n == "pc" or name == "pc-killed")]
        row.pc_rc = stop(pc)
        row.dsp_rc = stop(dsp)
        if row.dsp_end_ms is None and dsp.returncode is not None:
            row.note += " spm dsp ended on the script's SIGINT;"
        row.left = _left(instance)
        if name == "both-killed":       # the next start on what the killed pair left
            nlog = work / f"{name}-next.log"
            try:
                nxt = _start_dsp(instance, nlog, extra)
                row.said = "next spm dsp: ready" + "".join(
                    f"; {ln.strip()}" for ln in nlog.read_text().splitlines()
                    if "stale" in ln or "recover" in ln or "reap" in ln)[:300]
            except RuntimeError as exc:
                row.said = f"next spm dsp: {exc}"
            stop(nxt)
        texts = dlog.read_text() + plog.read_text()
        row.traceback = "Traceback" in texts
        said = [ln.strip() for ln in texts.splitlines()
                if any(w in ln for w in ("vanished", "went to", "lost", "stopping by itself",
                                         "gone", "stopped"))]
        if said and not row.said:
            row.said = " | ".join(dict.fromkeys(said))[:400]
        ends = [ln.strip() for ln in plog.read_text().splitlines()
                if ln.startswith("spm pc:") or ln.startswith("done")]
        row.outcome = ends[-1][:300] if ends else ""
        rows = np.concatenate(chunks) if chunks else np.zeros(0, TELEMETRY)
        # A stall's own effects: up to WINDOW_S after it (what the loaded VM does to the rest
        # of the run is in the exit code and the states); a kill's: to the end.
        window = int((STALLS[name][1] + WINDOW_S) * 1e9) if name in STALLS else None
        figures(row, rows, t0, window)
        return row
    finally:
        for p in (pc, dsp, nxt):
            if p is not None and p.poll() is None:
                os.kill(p.pid, signal.SIGCONT)        # never leave one stopped
        stop(pc)
        stop(dsp)
        stop(nxt)
        if ring is not None:
            del ring
        if seg is not None:
            seg.dsp.release()
            seg.buf.release()
            seg.mm.close()
        if _left(instance):
            reap(instance, 0)
            reap_lock(instance)
        row.load = load_average()
        keep = getattr(args, "keep", None)
        if keep is not None and chunks:        # the ticks and logs, to look into a run
            stem = Path(keep) / f"{name}-{time.strftime('%H%M%S')}"
            np.save(f"{stem}.npy", np.concatenate(chunks))
            for log in (dlog, plog):
                if log.exists():
                    Path(f"{stem}-{log.name}").write_text(log.read_text())


def attempts(name: str, args, work: Path) -> Row:
    """``live`` up to ``args.attempts`` times: a run the loaded machine ended before the act
    (a watchdog bite, a following error after a ~100 ms loss of both vCPUs) is no trial of
    the act; each such run said, the last row returned."""
    for attempt in range(args.attempts):
        row = live(name, args, work)
        if row.ran or attempt + 1 == args.attempts:
            return row
        print(line(row) + "; again", flush=True)
    raise ValueError(f"--attempts: found {args.attempts}, expected at least 1")


def second_dsp(args, work: Path) -> Row:
    """A second ``spm dsp`` on the instance of one that serves: exit code, message, time."""
    row = Row("second-dsp")
    instance = f"fsuite-{os.getpid()}-second"
    first = None
    try:
        first = _start_dsp(instance, work / "second-1.log", list(args.set))
        t0 = time.monotonic()
        p = subprocess.run([sys.executable, "-m", "pc_host.cli", "dsp", "--no-mlock",
                            *_sets(instance, list(args.set))], cwd=REPO, capture_output=True,
                           text=True, timeout=EXIT_S,
                           env={**os.environ, "PYTHONPATH": str(REPO)})
        row.ran = True
        row.dsp_end_ms, row.dsp_rc = (time.monotonic() - t0) * 1e3, p.returncode
        row.said = p.stderr.strip().splitlines()[-1] if p.stderr.strip() else ""
        row.traceback = "Traceback" in p.stderr
        serving = first.poll() is None          # the first must serve on
        row.note = f"the first {'served on' if serving else 'ended'}, exit {stop(first)} on SIGINT"
        row.left = _left(instance)
    finally:
        stop(first)
        if _left(instance):
            reap(instance, 0)
            reap_lock(instance)
        row.load = load_average()
    return row


def _patch(instance: str, name: str, value) -> None:
    with open(segment_path(instance), "r+b") as f:
        h = np.frombuffer(bytearray(f.read(HEADER.itemsize)), HEADER)[0]
        h[name] = value
        h["header_crc32"] = header_crc(h.tobytes())
        f.seek(0)
        f.write(h.tobytes())


def _left_by(instance: str, pid: int) -> None:
    """A segment of ``instance`` whose DSP side is ``pid``, its heartbeat now, left behind."""
    dp = Dpram.create(load_config(overrides=[f'dpram.instance="{instance}"']).dpram, Side.DSP)
    seg = dp.segment
    with side_words(seg.buf, seg.map, Side.DSP) as words:
        words[0], words[2] = pid, now_ns()
    seg.owner, seg.side = False, None
    dp.close()


def segments(args, work: Path) -> list[Row]:
    """``spm dsp`` and ``spm pc`` on segments they must not use as they are."""
    out = []
    dead = subprocess.Popen(["true"])
    dead.wait()

    def stale(i):
        _left_by(i, dead.pid)

    def corrupt(i):
        with open(segment_path(i), "wb") as f:
            f.write(b"\x5a" * 4096)

    def version(i):
        _left_by(i, os.getpid())
        _patch(i, "map_version", MAP_VERSION + 1)

    def foreign(i):
        _left_by(i, os.getpid())
        os.chown(segment_path(i), 65534, -1)

    kinds = [("stale", stale), ("corrupt", corrupt), ("other-version", version)]
    if os.geteuid() == 0:
        kinds.append(("foreign-owned", foreign))
    for kind, make in kinds:
        for cmd in ("pc", "dsp"):       # the PC first: spm dsp recovers a stale one
            row = Row(f"segment {kind}, spm {cmd}")
            instance = f"fsuite-{os.getpid()}-{kind}"
            try:
                if not _left(instance):
                    make(instance)
                argv = (["dsp", "--no-mlock", "--floor-s", "0"] if cmd == "dsp" else
                        ["pc", "--no-telemetry", "--trajectory", "ptp:x=1mm,T=0.1"])
                t0 = time.monotonic()
                p = subprocess.Popen([sys.executable, "-m", "pc_host.cli", *argv,
                                      *_sets(instance, list(args.set))], cwd=REPO, text=True,
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     env={**os.environ, "PYTHONPATH": str(REPO)})
                # A DSP that took the stale one serves: stopped once ready.
                rc = None
                lines: list[str] = []
                end = time.monotonic() + READY_S
                while time.monotonic() < end:
                    line = p.stderr.readline()
                    if not line:
                        break
                    lines.append(line.rstrip())
                    if "ready" in line:
                        row.note = "it served: stopped by SIGINT"
                        p.send_signal(signal.SIGINT)
                        break
                o, e = p.communicate(timeout=EXIT_S)
                lines += e.splitlines()
                rc = p.returncode
                row.ran = True
                row.dsp_end_ms = (time.monotonic() - t0) * 1e3
                (setattr(row, "dsp_rc", rc) if cmd == "dsp" else setattr(row, "pc_rc", rc))
                said = [ln for ln in lines if segment_path(instance) in ln]
                row.said = (said or lines or [""])[0][:300]
                row.traceback = any("Traceback" in ln for ln in lines)
                row.left = _left(instance)
            finally:
                if cmd == "dsp" or not row.ran:
                    path = segment_path(instance)
                    if os.path.exists(path):
                        os.unlink(path)
                    for n in _left(instance):
                        try:
                            os.unlink(os.path.join(SHM_DIR, n))
                        except OSError:
                            pass
                row.load = load_average()
            out.append(row)
    return out


BOARD = {"encoder-jump": ["encoder_jump.enabled=true"],
         "amplifier": ["amplifier.enabled=true"],
         "encoder-freeze": ["encoder_freeze.enabled=true"],
         "dac-stuck-0v": ["dac_stuck.enabled=true", "dac_stuck.volts=0.0"],
         "dac-stuck-10v": ["dac_stuck.enabled=true", "dac_stuck.volts=10.0"]}
BOARD_AT_S = 5.0         # plant time of the injection: paper-smooth mid-track


def board(args, work: Path) -> list[Row]:
    """The simulated board's own faults, ``spm sim --trajectory paper-smooth`` (lock-step,
    deterministic) with the fault at ``BOARD_AT_S``: the figures of the run folder's
    telemetry, ``deviation`` the true pose's from the injection's (translation, rotation)."""
    out = []
    for name, keys in BOARD.items():
        row = Row(f"board {name}")
        sets = [f"plant.faults.{k}" for k in keys]
        sets.append(f"plant.faults.{keys[0].split('.')[0]}.at_s={BOARD_AT_S}")
        folder = work / f"sim-{name}"
        cmd = ["sim", "--trajectory", "paper-smooth", "--out", str(folder),
               *[x for o in [*sets, *args.set] for x in ("--set", o)]]
        t0 = time.monotonic()
        p = subprocess.run([sys.executable, "-m", "pc_host.cli", *cmd], cwd=REPO, text=True,
                           capture_output=True, timeout=EXIT_S * 10,
                           env={**os.environ, "PYTHONPATH": str(REPO)})
        row.ran, row.dsp_rc = True, p.returncode
        row.dsp_end_ms = (time.monotonic() - t0) * 1e3
        flat = " ".join(p.stdout.split())         # the console wraps its lines at its width
        said = re.findall(r"(?:run )?(?:NOT |not )?completed[^;|]*", flat)
        row.said = said[-1].strip() if said else ""
        row.traceback = "Traceback" in p.stderr
        row.note = " spm " + " ".join(cmd[:3] + [x for o in sets for x in ("--set", o)]) + ";"
        rows = np.load(folder / "telemetry.npy")
        at = int(BOARD_AT_S * 1e9)
        figures(row, rows, at)
        fb = rows["feedback"]
        pose = rows["true_pose_m_rad"][fb["t_ns"] >= at]
        if pose.size:
            row.pose_mm = float(np.linalg.norm(pose[:, :3] - pose[0, :3], axis=1).max() * 1e3)
            row.pose_deg = float(np.degrees(np.abs(pose[:, 3:] - pose[0, 3:]).max()))
        driven = np.flatnonzero(np.isin(fb["state"], _DRIVEN))
        if driven.size:
            row.off_step_n = float(np.abs(fb["u_n"][driven[-1]]).max())
        row.load = load_average()
        out.append(row)
    return out


def _f(v, fmt="{:.1f}") -> str:
    return "-" if v is None else fmt.format(v)


def line(r: Row) -> str:
    if not r.ran:
        return f"{r.scenario}: not run ({r.note.strip()}); load {r.load}"
    if r.scenario.startswith("board"):
        return (f"{r.scenario}: detect {_f(r.detect_ms)} ms ({r.detected or '-'}); drives off "
                f"{_f(r.off_ms)} ms; pose moved {_f(r.pose_mm, '{:.2f}')} mm, "
                f"{_f(r.pose_deg, '{:.2f}')} deg; du {_f(r.du_n)} N a tick (track "
                f"{_f(r.track_du_n)}; off step {_f(r.off_step_n)}); exit {r.dsp_rc}, "
                f"{r.said or '-'}; traceback {r.traceback};{r.note} load {r.load}")
    if r.scenario.startswith("segment") or r.scenario == "second-dsp":   # a refusal
        return (f"{r.scenario}: exit {r.dsp_rc if r.pc_rc is None else r.pc_rc} after "
                f"{_f(r.dsp_end_ms, '{:.0f}')} ms{' (' + r.note + ')' if r.note else ''}"
                f"; left {r.left or 'none'}; traceback {r.traceback}; said: {r.said or '-'}; "
                f"load {r.load}")
    return (f"{r.scenario}: speed {_f(r.speed_mps, '{:.3f}')} m/s; detect {_f(r.detect_ms)} ms "
            f"({r.detected or '-'}); hold/stop {_f(r.hold_ms)} ms; drives off {_f(r.off_ms)} ms;"
            f" du {_f(r.du_n)} N a tick at {_f(r.du_at_ms)} ms (track {_f(r.track_du_n)});"
            f" dev {_f(r.dev_mm, '{:.2f}')} mm (track {_f(r.track_dev_mm, '{:.2f}')});"
            f" ramp {_f(r.ramp_ms)} ms, past its stop {_f(r.past_mm, '{:.3f}')} mm;"
            f" drift after off {_f(r.drift_mm, '{:.3f}')} mm; dsp exit {r.dsp_rc} at "
            f"{_f(r.dsp_end_ms, '{:.0f}')} ms; pc exit {r.pc_rc} at "
            f"{_f(r.pc_end_ms, '{:.0f}')} ms; left {r.left or 'none'};"
            f" alive at its bound {r.alive or 'none'}; traceback {r.traceback}; lost rows "
            f"{r.lost_rows}; states {r.states}; spm pc: {r.outcome or '-'}; said: {r.said or '-'};"
            f"{r.note} load {r.load}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", default=",".join(SCENARIOS))
    ap.add_argument("--trajectory", default="paper")
    ap.add_argument("--at-s", type=float, default=2.0)
    ap.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE")
    ap.add_argument("--json", action="store_true", help="one JSON object a scenario too")
    ap.add_argument("--keep", type=Path, default=None, metavar="DIR",
                    help="save each run's telemetry (.npy) and both logs there")
    ap.add_argument("--attempts", type=int, default=3,
                    help="runs a scenario may take to reach its act still RUNNING")
    args = ap.parse_args(argv)
    names = [n for n in args.only.split(",") if n]
    unknown = [n for n in names if n not in SCENARIOS]
    if unknown:
        ap.error(f"--only: found {','.join(unknown)}, expected some of {','.join(SCENARIOS)}")
    print(f"fault suite: {','.join(names)}; --trajectory {args.trajectory}, act at "
          f"{args.at_s:g} s into RUNNING, --set {args.set or 'none'}; load {load_average()}",
          flush=True)
    ok = True
    with tempfile.TemporaryDirectory(prefix="spm-fsuite-") as tmp:
        for name in names:
            if name == "segments":
                rows = segments(args, Path(tmp))
            elif name == "board":
                rows = board(args, Path(tmp))
            elif name == "second-dsp":
                rows = [second_dsp(args, Path(tmp))]
            else:
                rows = [attempts(name, args, Path(tmp))]
            for r in rows:
                ok &= r.ran
                print(line(r), flush=True)
                if args.json:
                    print(json.dumps(asdict(r)), flush=True)
    print(f"load average {load_average()}", flush=True)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
