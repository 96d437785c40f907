"""The soak's smaller pieces: the series, the floor's parsing, the verdicts, the comparison,
the duration option."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pc_host.cli._soak_cmd import duration
from pc_host.soak import compare, flatten
from pc_host.soak._floor import merge_block, parse_cyclictest, run_block
from pc_host.soak._resources import fd_verdict, growth, rss_verdict
from pc_host.soak._series import IntervalSeries, empty_interval
from pc_host.soak._summary import _tracking
from shared.latency import rate_ratio
from shared.realtime import RealtimeOptions


def test_a_full_series_merges_pairs_and_keeps_every_peak():
    s = IntervalSeries(4)
    for i in range(16):
        r = empty_interval()
        r["start_s"], r["end_s"], r["ticks"] = i, i + 1, 10
        r["lateness_max_ns"] = 9_000_000 if i == 5 else i
        r["fifo_min"] = 3 if i == 11 else 40
        s.append(r)
    rows = s.rows
    assert len(rows) <= 4
    assert rows["ticks"].sum() == 160 and rows["start_s"][0] == 0 and rows["end_s"][-1] == 16
    assert rows["lateness_max_ns"].max() == 9_000_000 and rows["fifo_min"].min() == 3


def test_cyclictest_json_gives_ticks_missed_deadlines_and_stalls():
    doc = {"thread": {"0": {"histogram": {"10": 990, "1500": 3, "2500": 1},
                            "cycles": 996, "max": 250_000}}}   # 2 beyond the range
    b = parse_cyclictest(doc, 1, 1_000_000)
    assert b.ticks == 996 and b.stalls == 3 + 1 + 2
    assert b.missed == 3 * 1 + 1 * 2 + 2 * 250
    assert b.max_ns == 250_000_000 and b.row is not None


def test_the_bare_loop_floor_runs_in_a_child_at_the_asked_pacing():
    b = run_block(0.5, 1_000_000, RealtimeOptions(priority=0, mlock=False), None)
    assert b.tool == "bare loop" and b.ticks == 500


def test_the_rate_ratio_scales_with_the_exposure():
    r1, lo1, hi1 = rate_ratio(20, 10)
    r2, lo2, hi2 = rate_ratio(20, 10, exposure=2.0)       # a twice as long: same rate
    assert r1 == 2.0 and r2 == 1.0
    assert lo2 == pytest.approx(lo1 / 2) and hi2 == pytest.approx(hi1 / 2)
    assert lo1 < 2.0 < hi1


def test_growth_after_the_first_minute_decides_the_verdicts():
    t = np.arange(0, 600, 10.0)
    flat = np.where(t < 60, 100e6, 120e6)                   # grew only in the first minute
    assert rss_verdict(growth(t, flat))["verdict"] == "no growth"
    leak = 120e6 + (t - 60) * 10_000                         # 5.4 MB in 9 min
    assert rss_verdict(growth(t, leak))["verdict"] == "GROWTH"
    assert fd_verdict(growth(t, np.where(t > 300, 9, 8)))["verdict"] == "GROWTH"
    assert rss_verdict(growth(t[:5], flat[:5]))["verdict"].startswith("not measured")


def test_what_one_repetition_holds_is_not_growth_a_leak_is():
    """Samples fall during repetitions and between them: the PC's descriptors and memory
    come and go with each one; only a rise of the lows is growth."""
    t = np.arange(0, 600, 10.0)
    phase = (np.arange(len(t)) % 3 == 0)                  # a third of the samples between
    fds = np.where(phase, 19, 25)
    fds[6] = 19                                           # the first after 60 s: between
    assert fd_verdict(growth(t, fds))["verdict"] == "no growth"
    assert fd_verdict(growth(t, fds + (t > 300)))["verdict"] == "GROWTH"   # one left open
    rss = np.where(phase, 230e6, 240e6)
    assert rss_verdict(growth(t, rss))["verdict"] == "no growth"
    leak = rss + (t - 60).clip(0) * 80e3                  # 0.33 MB a repetition of 4 s
    v = rss_verdict(growth(t, leak))
    assert v["verdict"] == "GROWTH" and v["rise_mb"] > 10


def test_drift_compares_the_last_complete_repetition_with_the_first():
    reps = [{"exit_code": 0, "tracking_rms_m": v, "tracking_max_m": 2 * v}
            for v in (100e-6, 101e-6, 104e-6)]
    assert _tracking(reps)["verdict"] == "no drift"
    reps.append({"exit_code": 0, "tracking_rms_m": 106e-6, "tracking_max_m": 0.0})
    assert _tracking(reps)["verdict"] == "DRIFT"
    reps.append({"exit_code": 1, "tracking_rms_m": 100e-6, "tracking_max_m": 0.0})
    assert _tracking(reps)["last_rms_m"] == 106e-6       # a held one is not the last


def test_compare_gives_the_ratio_of_every_figure(tmp_path):
    for name, late in (("a", 100), ("b", 150)):
        (tmp_path / name).mkdir()
        (tmp_path / name / "soak.json").write_text(json.dumps({
            "timing": {"lateness_ns": {"p99": late, "max": None}, "ticks": 10},
            "series": {"ticks": [1, 2]}, "soak": {"stopped_on_request": False}}))
    rows = {k: (x, y, r) for k, x, y, r in compare(tmp_path / "a", tmp_path / "b")}
    assert rows["timing.lateness_ns.p99"] == (100, 150, 1.5)
    assert rows["timing.ticks"][2] == 1.0
    assert not any(k.startswith("series") for k in rows)
    assert "timing.lateness_ns.max" not in flatten({"timing": {"lateness_ns": {"max": None}}})


@pytest.mark.parametrize("text, seconds", [("90", 90), ("90s", 90), ("10m", 600),
                                           ("8h", 28800), ("1.5m", 90)])
def test_durations_read_as_users_write_them(text, seconds):
    assert duration(text) == seconds


@pytest.mark.parametrize("text", ["0", "-1m", "10x", ""])
def test_a_bad_duration_is_refused_naming_it(text):
    import argparse

    with pytest.raises(argparse.ArgumentTypeError, match="expected a duration"):
        duration(text)


def test_floor_blocks_keep_their_figures_and_one_merged_histogram():
    from pc_host.soak._hist import quantiles_of

    doc = {"thread": {"0": {"histogram": {"12": 900, "40": 99}, "cycles": 1000,
                            "max": 2500}}}
    blocks, total = [], None
    for _ in range(3):
        blocks.append(parse_cyclictest(doc, 1.0, 1_000_000))
        total = merge_block(blocks[-1], total)
    assert all(b.row is None for b in blocks)        # no histogram kept per block
    assert quantiles_of(total)["count"] == 3 * quantiles_of(
        parse_cyclictest(doc, 1.0, 1_000_000).row)["count"]
    assert merge_block(blocks[0], total) is total    # a block without a row adds nothing
