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


def test_cyclictest_gaps_from_the_host_gap_on_are_counted_apart():
    from shared.host_steal import HOST_GAP_NS

    at_gap = HOST_GAP_NS // 1000
    doc = {"thread": {"0": {"histogram": {"10": 900, str(at_gap - 1): 2, str(at_gap): 3},
                            "cycles": 906, "max": 150_000}}}   # 1 beyond the range
    b = parse_cyclictest(doc, 1, 1_000_000)
    per_gap = HOST_GAP_NS // 1_000_000
    assert b.host_gaps == 3 + 1                            # the bin just short is not one
    assert b.host_missed == 3 * per_gap + 150
    assert b.missed == b.host_missed + 2 * (per_gap - 1)


def test_the_target_is_judged_outside_the_host_gaps_by_one_rule_on_both_sides():
    from pc_host.soak._summary import _versus_floor

    floor = {"ticks": 100_000, "missed_deadlines": 12, "stalls_over_1ms": 10, "host_gaps": 0,
             "missed_in_host_gaps": 0}
    # 400,000 servo ticks: 4 host gaps of 100 deadlines, and 40 of its own (12 / 100k on
    # the floor: 48 / 400k would be the same rate)
    v = _versus_floor(400_000, 440, 40, floor, {"count": 4, "missed": 400})
    assert v["missed_ratio"] > 9                           # all of them: the host's hour
    assert v["outside_host_gaps"]["missed_ratio"] == pytest.approx(40 / 48)
    assert v["missed_target_met"] is True
    assert v["host_gaps"]["per_minute"]["servo"] == pytest.approx(4 / 400_000 * 60_000)
    worse = _versus_floor(400_000, 400 + 80, 40, floor, {"count": 4, "missed": 400})
    assert worse["outside_host_gaps"]["missed_ratio"] == pytest.approx(80 / 48)
    assert worse["missed_target_met"] is False             # the code's own misses count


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


def _series(t, **columns):
    from pc_host.soak._series import DTYPE, empty_interval

    rows = np.repeat(empty_interval()[None], len(t))
    rows["end_s"] = t
    for name, values in columns.items():
        rows[name] = values
    assert rows.dtype == DTYPE
    return rows


def test_the_growth_verdicts_read_the_samples_at_rest_not_the_phase_of_a_sample():
    """The interval ends fall at any phase; the samples at rest at one: RSS that rises and
    falls with each repetition (an early low, later highs) is judged on its samples at
    rest, and a rise there is growth whatever the interval ends say."""
    from pc_host.soak._summary import _resources

    t = np.arange(10, 610, 10.0)
    by_phase = np.where(t < 150, 200e6, 210e6)       # the intervals' lows: 10 MB "rise"
    series = _series(t, pc_rss_b=by_phase, dsp_rss_b=500e6, pc_fds=12, dsp_fds=8,
                     pc_heap_b=30e6, pc_cpu_s=t * 0.1, dsp_cpu_s=t * 0.4)
    assert _resources(series, [])["pc"]["sampled"] == "interval ends"
    assert _resources(series, [])["pc"]["rss"]["verdict"] == "GROWTH"

    def reps(rss, heap):
        return [{"index": i, "rest": {"t_s": float(ts), "pc_rss_b": r, "dsp_rss_b": 500e6,
                                      "pc_fds": 12, "dsp_fds": 8, "pc_heap_b": h}}
                for i, (ts, r, h) in enumerate(zip(np.arange(15, 600, 15.0), rss, heap))]

    n = len(np.arange(15, 600, 15.0))
    flat = _resources(series, reps([195e6] * n, [30e6] * n))
    assert flat["pc"]["sampled"] == "at rest" and flat["pc"]["rss"]["verdict"] == "no growth"
    assert flat["pc"]["heap_in_use"]["verdict"] == "no growth"
    rising = 195e6 + np.arange(n) * 200e3                   # 0.2 MB a repetition
    leak = _resources(series, reps(rising, 30e6 + np.arange(n) * 200e3))
    assert leak["pc"]["rss"]["verdict"] == "GROWTH"
    assert leak["pc"]["heap_in_use"]["verdict"] == "GROWTH"  # in use: a leak, not the cache
    no_rest = _resources(series, [{"index": 1, "rest": None}, {"index": 2, "rest": None}])
    assert no_rest["pc"]["sampled"] == "interval ends"


def test_records_spilled_to_disk_read_back_in_order_and_as_plain_values(tmp_path):
    from pc_host.soak._spill import RecordSpill

    spill = RecordSpill(tmp_path / "reps.jsonl")
    assert spill.read() == [] and spill.count == 0
    spill.append({"index": 1, "rms": np.float64(1e-4), "bad": float("nan")})
    # flushed as it comes: a soak killed now leaves this record on disk
    assert (tmp_path / "reps.jsonl").read_text().count("\n") == 1
    spill.append({"index": 2, "list": np.arange(3)})
    assert spill.read() == [{"index": 1, "rms": 1e-4, "bad": None},
                            {"index": 2, "list": [0, 1, 2]}]
    spill.close()
    assert spill.count == 2 and len(RecordSpill(tmp_path / "reps.jsonl").read()) == 2


def test_the_heap_in_use_follows_what_is_allocated():
    from pc_host.soak._resources import heap_in_use_b

    before = heap_in_use_b()
    if before < 0:
        pytest.skip("no glibc mallinfo2 here")
    block = np.ones(64 * 2**20 // 8)                        # 64 MiB through malloc
    assert heap_in_use_b() - before >= 60 * 2**20
    del block
    assert heap_in_use_b() - before < 8 * 2**20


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
