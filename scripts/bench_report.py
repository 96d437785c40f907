"""The report of a run as the run grows: peak memory, wall and CPU time of the report.

From one recorded run folder (``--from``, e.g. ``spm sim --trajectory paper --out runs/p``)
it makes synthetic runs of ``--seconds`` each (the telemetry and models tiled end to end,
ticks and times renumbered, the track phase spanning them all: the tiles' joins are steps,
which the report excludes as it does any), then writes each one's report in a child process
and prints its wall and CPU time, the figures' share (matplotlib's import apart), and the
child's peak resident memory
(``ru_maxrss`` of the child, which counts the memory-mapped log's pages it touched), with
the per-second growth and the 1 h extrapolation it implies. ``--before REV``: the same runs
also with ``pc_host/report`` as it was at git revision REV (the rest of the tree as it is),
in the same invocation, and the ratio after / before. CPU time is the figure to compare on a
loaded machine (wall time there measures the other jobs). Targets (issue 18): <= 600 MB
peak for a 1 h run; the figures of the 13 s run within 1 s.

    python scripts/bench_report.py --from runs/p [--seconds 13,60,300] [--before REV] [--keep DIR]
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from pc_host.runlog import (  # noqa: E402
    CONFIG_FILE,
    DYNAMICS_FILE,
    RUN_FILE,
    TELEMETRY_FILE,
    NpyStream,
)
from shared.records import DYNAMICS, TELEMETRY  # noqa: E402

_CHILD = """
import json, resource, sys, time
sys.path.insert(0, {repo!r})
import pc_host
if {before!r}:
    pc_host.__path__.insert(0, {before!r})     # pc_host.report from there, the rest from here
import pc_host.report._report as R
from pc_host.runlog import load_run
t0, c0 = time.perf_counter(), time.process_time()
run = load_run({folder!r})
if hasattr(R, "report_pass"):                  # one pass of chunks: report and series
    from pc_host.report._figures import draw_figures
    report, series, timing = R.report_pass(run)
    draw = lambda: draw_figures(run, report, series, timing, {folder!r})
else:                                          # before: whole-run arrays
    from pc_host.report import recompute, write_figures
    off = recompute(run.config, run.telemetry)
    report = R.compute_report(run, offline=off)
    draw = lambda: write_figures(run, report, {folder!r}, offline=off)
t1, c1 = time.perf_counter(), time.process_time()
from matplotlib.figure import Figure            # its import apart: a fixed cost of ~0.4 s
ti, ci = time.perf_counter(), time.process_time()
draw()
t2, c2 = time.perf_counter(), time.process_time()
peak_kib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(json.dumps({{"report_s": t1 - t0, "figures_s": t2 - ti, "report_cpu_s": c1 - c0,
                  "import_s": ti - t1, "import_cpu_s": ci - c1, "figures_cpu_s": c2 - ci,
                  "peak_mib": peak_kib / 1024, "ticks": len(run.telemetry)}}))
"""


def synthetic(source: Path, seconds: float, out: Path) -> int:
    """A run of ``seconds`` in ``out`` tiled from ``source``'s log; its tick count."""
    tel = np.load(source / TELEMETRY_FILE, mmap_mode="r")
    dyn = np.load(source / DYNAMICS_FILE, mmap_mode="r")
    meta = json.loads((source / RUN_FILE).read_text())
    period = int(meta["period_ns"])
    n_total = max(1, int(seconds * 1e9 / period))
    span = int(tel["feedback"]["tick"][-1] - tel["feedback"]["tick"][0]) + 1
    out.mkdir(parents=True)
    shutil.copy(source / CONFIG_FILE, out / CONFIG_FILE)
    ts, ds = NpyStream(out / TELEMETRY_FILE, TELEMETRY), NpyStream(out / DYNAMICS_FILE, DYNAMICS)
    done, k = 0, 0
    while done < n_total:
        shift = k * span
        part = np.array(tel[:min(len(tel), n_total - done)])
        for path in (("feedback", "tick"), ("setpoint", "tick"), ("status", "model_tick"),
                     ("status", "setpoint_tick")):
            col = part[path[0]][path[1]]
            col[col >= 0] += shift
        part["feedback"]["t_ns"] += shift * period
        ts.append(part)
        d = np.array(dyn)
        d["tick"] += shift
        ds.append(d)
        done += len(part)
        k += 1
    ts.close()
    ds.close()
    first = int(np.load(out / TELEMETRY_FILE, mmap_mode="r")["setpoint"]["tick"][0])
    meta["phases"] = {"track": [max(first, 0), max(first, 0) + n_total]}
    meta["log"]["rows"] = {"telemetry": ts.rows, "dynamics": ds.rows}
    (out / RUN_FILE).write_text(json.dumps(meta))
    return ts.rows


def measure(folder: Path, before: Path | None = None) -> dict:
    """The child's figures for ``folder``'s report (``before``: the old pc_host/report)."""
    t0 = time.perf_counter()
    code = _CHILD.format(repo=str(REPO), folder=str(folder), before=str(before or ""))
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=3600, check=False)
    if done.returncode != 0:
        raise SystemExit(f"the report of {folder} failed: {done.stderr[-800:]}")
    out = json.loads(done.stdout.strip().splitlines()[-1])
    out["wall_s"] = time.perf_counter() - t0
    return out


def old_report(rev: str, root: Path) -> Path:
    """``pc_host/report`` at git revision ``rev`` under ``root``/pc_host: a path for
    pc_host.__path__."""
    files = subprocess.run(["git", "-C", str(REPO), "ls-tree", "-r", "--name-only", rev,
                            "pc_host/report"], capture_output=True, text=True, check=True)
    for name in files.stdout.split():
        blob = subprocess.run(["git", "-C", str(REPO), "show", f"{rev}:{name}"],
                              capture_output=True, check=True).stdout
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_bytes(blob)
    return root / "pc_host"


def _line(label: str, m: dict) -> str:
    return (f"{label}: report {m['report_s']:.2f} s (CPU {m['report_cpu_s']:.2f} s), figures "
            f"{m['figures_s']:.2f} s (CPU {m['figures_cpu_s']:.2f} s; matplotlib's import "
            f"apart, {m['import_s']:.2f} s, CPU {m['import_cpu_s']:.2f} s), peak RSS "
            f"{m['peak_mib']:.0f} MiB")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--from", dest="source", required=True, type=Path,
                    help="a run folder to tile (spm sim or spm run)")
    ap.add_argument("--seconds", default="13,60,300",
                    help="the synthetic runs' lengths, s, increasing (default 13,60,300)")
    ap.add_argument("--before", metavar="REV", default=None,
                    help="also measure pc_host/report as at git revision REV")
    ap.add_argument("--keep", type=Path, default=None,
                    help="write the synthetic runs here (default: a temporary folder)")
    args = ap.parse_args()
    lengths = sorted(float(x) for x in args.seconds.split(","))
    if not lengths or lengths[0] <= 0 or lengths[-1] > 3600:
        ap.error(f"--seconds: found {args.seconds!r}, expected lengths in 0 .. 3600 s")
    root = args.keep or Path(tempfile.mkdtemp(prefix="bench-report-"))
    old = tempfile.mkdtemp(prefix="bench-report-old-") if args.before else None
    versions = [("now", None)]
    rows = {"now": []}
    try:
        if args.before:
            versions.insert(0, (f"at {args.before}", old_report(args.before, Path(old))))
            rows[versions[0][0]] = []
        for s in lengths:
            folder = root / f"run-{s:g}s"
            ticks = synthetic(args.source, s, folder)
            print(f"{s:7g} s ({ticks:,} ticks):", flush=True)
            for label, path in versions:
                m = measure(folder, path)
                rows[label].append((s, m))
                print("   " + _line(label, m), flush=True)
            if args.before:
                (_, b), (_, a) = rows[versions[0][0]][-1], rows["now"][-1]
                print(f"   now / before: figures CPU {a['figures_cpu_s'] / b['figures_cpu_s']:.2f}"
                      f" (wall {a['figures_s'] / b['figures_s']:.2f}), report CPU "
                      f"{a['report_cpu_s'] / b['report_cpu_s']:.2f}, peak RSS "
                      f"{a['peak_mib'] / b['peak_mib']:.2f}", flush=True)
            if args.keep is None:
                shutil.rmtree(folder)
    finally:
        if args.keep is None:
            shutil.rmtree(root, ignore_errors=True)
        if old:
            shutil.rmtree(old, ignore_errors=True)
    for label, _ in versions:
        if len(rows[label]) >= 2:
            # From the two longest runs: a shorter run's log may be read whole (below
            # MMAP_BYTES) where a longer one's is mapped, a step that is not a growth.
            (s0, m0), (s1, m1) = rows[label][-2], rows[label][-1]
            per_s = (m1["peak_mib"] - m0["peak_mib"]) / (s1 - s0)
            print(f"{label}: peak RSS grows {per_s:.2f} MiB a second of run from {s0:g} to "
                  f"{s1:g} s: 1 h -> about {m1['peak_mib'] + max(per_s, 0) * (3600 - s1):.0f}"
                  " MiB (target <= 600 MB)")


if __name__ == "__main__":
    main()
