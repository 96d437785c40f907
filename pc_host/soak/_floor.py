"""The machine's own floor beside the soak: a paced loop that does no work, run in blocks
between the repetitions (the DSP idles meanwhile), so that the servo and the floor see the
same machine by turns, as scripts/bench_servo.py alternates them.

The tool: Debian's ``cyclictest`` (package rt-tests: ``apt-get install rt-tests``) where
installed, at the DSP's SCHED_FIFO priority and period (``-p``, ``-i``, ``-m``; the PM QoS
latency request left alone unless the DSP asks for one, ``--default-system``); else the
project's bare loop (``shared.latency.measure_floor``, the servo's pacing: sleep, then spin
the last 200 us) in a child process with the DSP's real-time settings
(``python -m pc_host.soak._bare_floor``). Each block gives a ``FloorBlock``.
"""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
import tempfile
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from pc_host.soak._hist import as_int64, empty_row, quantiles_of
from shared import realtime
from shared.host_steal import HOST_GAP_NS
from shared.latency import record_values_into
from shared.realtime import RealtimeOptions

CYCLICTEST = "cyclictest"
# us: cyclictest's histogram range (one bin a microsecond); later wake-ups are overflows,
# counted at the block's maximum.
_HISTOGRAM_US = 100_000


@dataclass
class FloorBlock:
    """One block of the floor: ``tool`` (cyclictest / bare loop), ``seconds`` asked,
    ``ticks`` (wake-ups), ``missed`` (deadlines a wake-up a whole period late or more
    skipped), ``stalls`` (wake-ups >= 1 ms late), ``over_10ms``, ``max_ns``, ``p99_ns``;
    ``host_gaps``: wake-ups ``shared.host_steal.HOST_GAP_NS`` late or more (the host's on
    the VMs), ``host_missed``: the deadlines they skipped (of ``missed``); ``row``: the
    lateness histogram (a recorder row) where the tool gives one."""

    tool: str
    seconds: float
    ticks: int
    missed: int
    stalls: int
    over_10ms: int
    max_ns: int
    p99_ns: int
    host_gaps: int = 0
    host_missed: int = 0
    row: np.ndarray | None = None

    def as_dict(self) -> dict:
        d = asdict(self)
        d.pop("row")
        return d


def merge_block(block: FloorBlock, total: np.ndarray | None) -> np.ndarray | None:
    """Add ``block``'s histogram into ``total`` (a recorder row; None: a new one) and drop
    it from the block, which keeps its figures only; the total. A block's row is 221 kB:
    kept per block they were what grew (47 MB in a 10 min soak of 150 blocks)."""
    from pc_host.soak._aggregate import merge_row

    if block.row is None:
        return total
    if total is None:
        total = empty_row()
    merge_row(total, block.row)
    block.row = None
    return total


def tool_available() -> str | None:
    """The cyclictest on PATH, or None."""
    return shutil.which(CYCLICTEST)


def cyclictest_argv(exe: str, seconds: int, period_ns: int, options: RealtimeOptions,
                    json_path: Path) -> list[str]:
    argv = [exe, "-q", "-t", "1", "-i", str(max(1, period_ns // 1000)), "-D", str(seconds),
            "-h", str(_HISTOGRAM_US), f"--json={json_path}"]
    if options.priority > 0:
        argv += ["-p", str(options.priority)]
    if options.mlock:
        argv.append("-m")
    if options.cpu is not None:
        argv += ["-a", str(options.cpu)]
    if options.cpu_latency_us < 0:
        argv.append("--default-system")
    return argv


def parse_cyclictest(doc: dict, seconds: float, period_ns: int) -> FloorBlock:
    """A block from cyclictest's ``--json`` output (thread 0: its histogram in us, cycles,
    max)."""
    th = doc["thread"]["0"]
    hist = {int(k): int(v) for k, v in (th.get("histogram") or {}).items()}
    us = np.array(sorted(hist), dtype=np.int64)
    counts = np.array([hist[u] for u in us], dtype=np.int64)
    cycles, max_ns = int(th["cycles"]), int(th["max"]) * 1000
    over = max(0, cycles - int(counts.sum()))          # beyond the histogram's range
    row = empty_row()
    record_values_into(row, as_int64(np.repeat(np.maximum(us * 1000, 1), counts)))
    record_values_into(row, as_int64(np.full(over, max_ns)))
    ns = us * 1000
    per_bin = counts * (ns // period_ns)
    over_missed = over * (max_ns // period_ns)
    missed = int(per_bin.sum()) + over_missed
    stalls = int(counts[ns >= 1_000_000].sum()) + over
    over_10 = int(counts[ns >= 10_000_000].sum()) + over
    host = ns >= HOST_GAP_NS
    host_gaps = int(counts[host].sum()) + over
    host_missed = int(per_bin[host].sum()) + over_missed
    p99 = quantiles_of(row)["p99"] or 0
    return FloorBlock("cyclictest", seconds, cycles, missed, stalls, over_10, max_ns, p99,
                      host_gaps, host_missed, row)


def run_block(seconds: float, period_ns: int, options: RealtimeOptions,
              cyclictest: str | None) -> FloorBlock:
    """One block of ``seconds`` (cyclictest: whole seconds, at least 1) with the tool
    given (None: the bare loop). Bounded: the child is killed after its time + 30 s."""
    if cyclictest:
        secs = max(1, math.ceil(seconds))
        with tempfile.TemporaryDirectory(prefix="spm-soak-floor-") as tmp:
            path = Path(tmp) / "cyclictest.json"
            subprocess.run(cyclictest_argv(cyclictest, secs, period_ns, options, path),
                           stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                           stderr=subprocess.DEVNULL, timeout=secs + 30, check=False)
            try:
                return parse_cyclictest(json.loads(path.read_text()), secs, period_ns)
            except (OSError, ValueError, KeyError):
                pass                            # refused or killed: the bare loop instead
    argv = [sys.executable, "-m", "pc_host.soak._bare_floor", "--seconds", repr(seconds),
            "--period-ns", str(period_ns), *realtime.argv_of(options)]
    done = subprocess.run(argv, stdin=subprocess.DEVNULL, capture_output=True, text=True,
                          timeout=seconds + 60, check=False)
    try:
        f = json.loads(done.stdout.strip().splitlines()[-1])
    except (IndexError, ValueError):
        raise RuntimeError(f"the bare floor loop failed (exit {done.returncode}): "
                           f"{done.stderr.strip()[-300:]}") from None
    lat = f["lateness_ns"]
    return FloorBlock("bare loop", seconds, f["ticks"], f["overruns"], f["gaps_over_1ms"],
                      f["gaps_over_10ms"], lat["max"], lat["p99"], f["host_gaps"],
                      f["host_missed"])
