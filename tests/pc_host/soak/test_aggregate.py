"""SoakAggregate: the soak's figures from synthetic telemetry, in a fixed footprint."""

from __future__ import annotations

import numpy as np
import pytest

from pc_host.soak import SoakAggregate
from pc_host.soak._hist import quantiles_of
from shared.records import TELEMETRY
from shared.servo_states import ServoState

P = 1_000_000           # ns, the period


def rows(ticks, *, late=None, state=ServoState.RUNNING, err=0.0, t0_ns=0):
    """TELEMETRY rows of ``ticks`` one period apart, tracking with a true error ``err`` (m)
    on leg 1; ``late`` {tick: lateness ns}."""
    ticks = np.asarray(ticks)
    r = np.zeros(len(ticks), TELEMETRY)
    r["feedback"]["tick"] = ticks
    r["feedback"]["t_ns"] = t0_ns + ticks * P
    r["feedback"]["state"] = state
    r["setpoint"]["tick"] = ticks
    r["truth_valid"] = 1
    r["true_l_m"][:, 0] = err
    r["status"]["exec_ns"] = 20_000
    r["status"]["fifo_level"] = 40
    r["status"]["model_tick"] = ticks - 2
    r["status"]["model_age_ticks"] = 2
    for tick, ns in (late or {}).items():
        r["status"]["lateness_ns"][ticks == tick] = ns
    # the DSP's running overrun count: each stall skips late // P deadlines
    missed = r["status"]["lateness_ns"] // P
    r["status"]["overruns"] = np.cumsum(missed)
    return r


def aggregate(**kw):
    kw.setdefault("context", 5)
    kw.setdefault("cost_s", 0.01)
    return SoakAggregate(P, 1.0, 0, **kw)


def test_a_stall_counts_every_period_it_covered_in_the_corrected_histogram():
    a = aggregate()
    a.telemetry(rows(range(100), late={50: 5_500_000}))
    a.close(100 * P)
    raw, corrected = a.total["lateness_raw_ns"], a.total["lateness_ns"]
    assert quantiles_of(raw)["count"] == 100
    # the 5.5 ms stall skipped 5 deadlines: 4.5, 3.5, 2.5, 1.5, 0.5 ms late
    assert quantiles_of(corrected)["count"] == 105
    assert a.overruns == 5 and a.stalls == 1
    assert quantiles_of(corrected)["max"] == quantiles_of(raw)["max"]


def test_gaps_from_the_host_gap_on_are_counted_apart_with_the_steal_the_dsp_measured():
    from shared.host_steal import HOST_GAP_NS

    a = aggregate()
    r = rows(range(300), late={50: HOST_GAP_NS - 1, 100: HOST_GAP_NS, 200: 100 * P,
                               250: 100 * P})
    r["status"]["host_paused_ns"][r["feedback"]["tick"] == 200] = 99 * P
    # a steal inside tick 249 (between its read and its write) makes tick 250's wake-up the
    # late one: the steal is in the row before it, here the last of a batch
    r["status"]["host_paused_ns"][r["feedback"]["tick"] == 249] = 99 * P
    a.telemetry(r[:250])
    a.telemetry(r[250:])
    a.close(300 * P)
    assert a.stalls == 4 and a.host_gaps == 3 and a.host_gaps_stolen == 2
    assert a.host_missed == HOST_GAP_NS // P + 200
    assert a.overruns == a.host_missed + (HOST_GAP_NS - 1) // P


def test_a_stall_is_an_event_with_its_state_and_its_cost_in_tracking_error():
    a = aggregate()
    a.begin_repetition(1, {"track": [0, 10_000]})
    r = rows(range(200), late={100: 2_000_000}, err=1e-6)
    r["true_l_m"][101:111, 0] = 50e-6               # the stall cost 49 um for 10 ticks
    a.telemetry(r)
    a.end_repetition({"exit_code": 0})
    (e,) = a.stall_events()
    assert e["tick"] == 100 and e["missed"] == 2 and e["state"] == ServoState.RUNNING
    assert e["repetition"] == 1
    assert e["error_after_m"] - e["error_before_m"] == pytest.approx(49e-6)


def test_a_host_pause_is_said_in_its_event_and_the_report():
    """A 100 ms wake-up of which the host stole 100 ms: the event carries the pause, the
    report's table a column for it."""
    from pc_host.soak._summary import _events

    a = aggregate()
    r = rows(range(200), late={100: 100_400_000})
    r["status"]["host_paused_ns"][100] = 100_000_000
    a.telemetry(r)
    a.close(200 * P)
    (e,) = a.stall_events()
    assert e["host_paused_ns"] == 100_000_000 and e["lateness_ns"] == 100_400_000
    (item,) = _events(a)["list"]
    assert item["host_pause_ms"] == 100.0 and item["stall_ms"] == pytest.approx(100.4)


def test_rows_a_new_pc_reads_again_from_the_ring_count_once():
    a = aggregate()
    a.telemetry(rows(range(0, 500)))
    a.telemetry(rows(range(300, 800)))               # the next PC's drain: 300..499 again
    assert a.ticks == 800


def test_the_worst_stalls_are_kept_with_their_context_rows():
    a = aggregate(worst=2)
    late = {100: 1_500_000, 300: 9_000_000, 500: 4_000_000}
    a.telemetry(rows(range(700), late=late))
    a.close(700 * P)
    events, kept = a.worst_rows()
    assert kept.shape == (2, 11)
    assert kept[0]["feedback"]["tick"].tolist() == list(range(295, 306))
    assert kept[1]["feedback"]["tick"][5] == 500            # the second worst, centred


def test_intervals_close_on_the_rows_clock_and_between_repetitions_on_poll():
    a = aggregate()
    a.telemetry(rows(range(0, 2500), late={1200: 3_000_000}))
    a.poll(5_000 * P)                               # no rows: a floor block, say
    s = a.series.rows
    assert s["ticks"].tolist() == [1000, 1000, 500, 0, 0]
    assert s["lateness_max_ns"][1] == 3_000_000 and s["overruns"].tolist()[:3] == [0, 3, 0]
    assert s["end_s"].tolist() == [1.0, 2.0, 3.0, 4.0, 5.0]


def test_the_tracking_error_of_a_repetition_is_over_its_track_phase_from_the_truth():
    a = aggregate()
    a.begin_repetition(1, {"track": [100, 199]})
    r = rows(range(300), err=0.0)
    r["true_l_m"][100:200, 0] = 6e-6                 # leg 1 off by 6 um while tracking
    r["true_l_m"][250, 0] = 1.0                      # outside the phase: not counted
    a.telemetry(r)
    rep = a.end_repetition({"exit_code": 0})
    assert rep["tracking_max_m"] == pytest.approx(6e-6)
    assert rep["tracking_rms_m"] == pytest.approx(6e-6 / np.sqrt(6))   # one leg of six


def test_the_footprint_does_not_grow_with_the_ticks():
    a = aggregate(series_capacity=8)
    for k in range(40):
        a.telemetry(rows(range(k * 1000, (k + 1) * 1000), late={k * 1000 + 7: 1_200_000}))
    assert a.series.n <= 8 and a.series.merges >= 2
    assert a.series.rows["ticks"].sum() == 40_000 - 1000   # the last interval still open
    assert a.ticks == 40_000 and a.n_events == 40


def _summary(a, repetitions=(), **kw):
    from types import SimpleNamespace

    from pc_host.soak import SoakSettings
    from pc_host.soak._summary import soak_summary
    from shared.config import load_config

    return soak_summary(config=load_config(), trajectory=SimpleNamespace(name="ptp"),
                        settings=SoakSettings(duration_s=1.0), aggregate=a,
                        repetitions=repetitions, floors=[],
                        dsp_timing=None, outcome="done", started=0.0, stopped=False,
                        wall_s=1.0, **kw)


def test_a_fault_found_between_repetitions_is_listed_and_makes_the_soak_not_clean():
    a = aggregate()
    a.begin_repetition(1, {"track": [0, 10_000]})
    a.telemetry(rows(range(100)))
    rep = a.end_repetition({"outcome": "completed", "exit_code": 0, "stopped": False,
                            "state": "IDLE", "faults": []})
    a.close(100 * P)
    assert _summary(a, [rep])["soak"]["exit_code"] == 0
    between = [{"after": "floor", "at_s": 12.0}]
    s = _summary(a, [rep], faults_between=between)
    assert s["soak"]["exit_code"] == 1 and s["repetitions"]["faults_between"] == between
    assert s["repetitions"]["held_or_faulted"] == []     # no repetition is blamed for it
    from pc_host.soak._report import markdown

    text = markdown(s)
    assert "found in FAULT after the floor (12 s)" in text and "Floor: " in text


def test_the_report_says_the_dsps_host_pauses_and_nothing_where_none_was_measured():
    from pc_host.soak._report import markdown

    a = aggregate()
    a.telemetry(rows(range(100)))
    a.close(100 * P)
    s = _summary(a)
    assert "Host pauses" not in markdown(s)                   # no DSP timing: nothing said
    s["timing"]["dsp"] = {"host_pauses": {"count": 3, "paused_ns": 300_000_000,
                                          "longest_ns": 100_000_000, "measured": True}}
    assert ("Host pauses: 3 (300 ms in all, the longest 100 ms): the VM's host stole the "
            "DSP's CPU and the emulated machine paused with it.") in markdown(s)
    s["timing"]["dsp"]["host_pauses"].update(count=0, paused_ns=0, longest_ns=0)
    assert "Host pauses: none" in markdown(s)
