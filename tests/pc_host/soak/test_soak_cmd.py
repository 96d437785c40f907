"""``spm soak`` end to end: a 60 s soak of both processes into its folder (slow), and the
comparison of two folders. Outcomes only: nothing here asserts on jitter."""

from __future__ import annotations

import json
import os
import re

import numpy as np
import psutil
import pytest

from shared.dpram import segment_path
from tests.processes import finished, free_port, spawn_cli

SOAK_S = 60
TIMEOUT_S = SOAK_S + 240.0       # the DSP's start (imports, warm-up), the last repetition


def _sets(instance: str) -> list[str]:
    return ["--set", f"dpram.instance='{instance}'", "--set", "host.settle_s=0.1",
            "--set", f"telemetry.port={free_port()}"]


@pytest.mark.slow
@pytest.mark.timeout(TIMEOUT_S + 30)
def test_a_60_s_soak_repeats_the_trajectory_and_reports_beside_the_floor(tmp_path):
    from hdrh.histogram import HdrHistogram
    from hdrh.log import HistogramLogReader

    instance, folder = f"soak-e2e-{os.getpid()}", tmp_path / "soak"
    p = spawn_cli("soak", "--duration", f"{SOAK_S}s", "--trajectory", "ptp:z=5mm,T=2",
                  "--out", str(folder), "--interval", "5", *_sets(instance))
    code, out, err = finished(p, TIMEOUT_S)
    s = json.loads((folder / "soak.json").read_text())
    reps = s["repetitions"]
    clean = not reps["held_or_faulted"] and not reps["faults_between"]
    assert code == (0 if clean else 1), out + err
    assert reps["count"] >= 3, out + err
    # every repetition completed or is named with its cause
    named = {h["index"] for h in reps["held_or_faulted"]}
    for r in reps["list"]:
        assert r["exit_code"] == 0 or (r["index"] in named and r["outcome"]), r
    t = s["timing"]
    assert t["ticks"] > 0.5 * SOAK_S * 1000 * (1 - s["soak"]["floor_share"])
    # corrected for coordinated omission: every stall adds the deadlines it skipped
    assert t["lateness_raw_ns"]["count"] == t["ticks"]
    assert t["lateness_ns"]["count"] == t["ticks"] + sum(e["missed"]
                                                         for e in t["events"]["list"])
    assert t["dsp"]["ticks"] >= t["ticks"]           # the DSP's own count of every tick
    assert s["floor"]["blocks"] >= 2 and s["floor"]["ticks"] > 0
    assert "stall_rate_ratio" in s["versus_floor"]
    # the target judged outside the host's gaps, said in both the summary and the report
    assert s["versus_floor"]["missed_target_judged"] == "outside the host's gaps"
    assert "outside the host's gaps" in out
    assert "Outside the host's gaps" in (folder / "report.md").read_text()
    series = s["series"]
    assert min(series["dsp_rss_b"]) > 0 and min(series["pc_fds"]) > 0   # both sampled
    # each repetition on disk as it ended, sampled at rest after it (the growth verdicts')
    spilled = [json.loads(line) for line in (folder / "repetitions.jsonl").open()]
    assert [r["index"] for r in spilled] == [r["index"] for r in reps["list"]]
    assert all(r["rest"]["pc_rss_b"] > 0 and r["rest"]["dsp_rss_b"] > 0 for r in spilled)
    assert len((folder / "floor_blocks.jsonl").read_text().splitlines()) == s["floor"]["blocks"]
    # the verdict needs two complete repetitions: on a loaded machine they may all hold
    assert s["tracking"]["verdict"] in (("no drift", "DRIFT") if reps["complete"] >= 2 else
                                        ("not measured (fewer than two complete repetitions)",))
    for name in ("report.md", "soak_timing.png", "soak_intervals.png", "soak_resources.png",
                 "soak_tracking.png", "config.toml", "dsp.log"):
        assert (folder / name).is_file(), name
    reader = HistogramLogReader(str(folder / "lateness.hlog"), HdrHistogram(1, 60 * 10**9, 3))
    total = 0
    while (h := reader.get_next_interval_histogram()) is not None:
        total += h.get_total_count()
    assert total == t["lateness_ns"]["count"]        # the log holds every interval
    if (folder / "worst_ticks.npy").exists():
        worst = np.load(folder / "worst_ticks.npy")
        assert worst.ndim == 2 and worst.shape[0] <= 16
    assert not os.path.exists(segment_path(instance))
    dsp_pid = int(re.search(r"DSP ready \(pid (\d+)\)", out + err).group(1))
    assert not psutil.pid_exists(dsp_pid) or psutil.Process(dsp_pid).status() == "zombie"
    p2 = spawn_cli("soak", "--compare", str(folder), str(folder))
    code2, out2, err2 = finished(p2, 60.0)
    assert code2 == 0, err2
    assert "| timing.ticks |" in out2 and "| 1 |" in out2


def test_compare_of_a_folder_without_soak_json_names_it(tmp_path):
    p = spawn_cli("soak", "--compare", str(tmp_path), str(tmp_path))
    code, _, err = finished(p, 60.0)
    assert code == 2 and "soak.json" in err
