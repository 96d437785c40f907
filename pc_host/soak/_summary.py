"""soak.json: the soak's figures, a pure function of its aggregate, floor blocks and facts.

Definitions (soak.json's ``definitions`` repeats them): lateness is the wake-up minus the
tick's deadline, corrected for coordinated omission (``lateness_ns``: a stall counts every
period it covered) and as logged (``lateness_raw_ns``); a stall is a wake-up >= 1 ms late;
missed deadlines are the DSP's overruns; the tracking error of a repetition is the leg
length from the plant's truth minus the setpoint's (true_l - l_d) over its track phase, RMS
over ticks and legs and max; "no drift": the last complete repetition's RMS within
DRIFT_PCT of the first's; "no growth": pc_host.soak._resources.
"""

from __future__ import annotations

import math
import os
import time

import numpy as np

from pc_host.soak._aggregate import HISTOGRAMS
from pc_host.soak._hist import at_least, quantiles_of
from pc_host.soak._resources import fd_verdict, growth, rss_verdict
from pc_host.soak._series import FIELDS
from shared.host_steal import HOST_GAP_NS
from shared.latency import rate_ratio
from shared.servo_states import ServoState

SOAK_VERSION = 1
DRIFT_PCT = 5.0
FLOOR_RATIO_TARGET = 1.5      # missed deadlines within this many times the floor's
DESIGN = ("each repetition is a spm pc-like run (PcHost: attach, approach from rest, track, "
          "stop at rest, detach) on one DSP process started as spm run starts it: the "
          "hand-over is soaked too, a HOLD or FAULT ends one repetition and not the soak")


def _ratio(a: float, b: float) -> float | None:
    return a / b if b else None


def _floor_block(floors, cyclictest: str | None, row) -> dict:
    """The floor's figures from its blocks and ``row``, their merged histogram (None: the
    tool gave none)."""
    tools = sorted({f.tool for f in floors})
    out = {
        "tool": ", ".join(tools) or None,
        "cyclictest": cyclictest,
        "note": None if cyclictest else ("cyclictest (rt-tests) was absent: the project's "
                                         "bare loop at the DSP's pacing and priority instead "
                                         "(apt-get install rt-tests)"),
        "blocks": len(floors), "seconds": float(sum(f.seconds for f in floors)),
        "ticks": int(sum(f.ticks for f in floors)),
        "missed_deadlines": int(sum(f.missed for f in floors)),
        "host_gaps": int(sum(f.host_gaps for f in floors)),
        "missed_in_host_gaps": int(sum(f.host_missed for f in floors)),
        "stalls_over_1ms": int(sum(f.stalls for f in floors)),
        "stalls_over_10ms": int(sum(f.over_10ms for f in floors)),
        "max_ns": int(max([f.max_ns for f in floors], default=0)),
        "p99_ns_by_block": [int(f.p99_ns) for f in floors],
        "lateness_ns": quantiles_of(row) if row is not None else None,
    }
    return out


def _versus_floor(servo_ticks: int, missed: int, stalls: int, floor: dict,
                  host: dict) -> dict:
    """The servo's missed deadlines and stalls per tick against the floor's, with the stall
    rate ratio's exact 95 % interval (shared.latency.rate_ratio) and whose they are.

    ``host``: the servo's gaps of HOST_GAP_NS or more (``count``, ``missed``). The target
    (``missed_target_met``) is judged on the deadlines missed outside such gaps, both sides
    by the same rule: a gap that long is the VM's host on these machines (each carried
    steal), and it falls on whichever loop's vCPU the host takes - its count over a soak is
    a few bursts of ~100 deadlines each, a figure of the hour and not of the code. Those
    gaps are compared apart, as rates (``host_gaps``)."""
    f_ticks = floor["ticks"]
    if not servo_ticks or not f_ticks:
        return {"verdict": "not measured (no floor or no servo ticks)"}
    exposure = servo_ticks / f_ticks
    ratio, lo, hi = rate_ratio(stalls, floor["stalls_over_1ms"], exposure=exposure)
    m_servo, m_floor = missed / servo_ticks, floor["missed_deadlines"] / f_ticks
    missed_ratio = _ratio(m_servo, m_floor)
    own_servo = max(0, missed - host["missed"])
    own_floor = max(0, floor["missed_deadlines"] - floor["missed_in_host_gaps"])
    own_ratio = _ratio(own_servo / servo_ticks, own_floor / f_ticks)
    # as if each missed deadline were a Poisson event: a lower bound of the spread (they
    # come a few to a stall), to read a ratio of small counts by
    _, own_lo, own_hi = rate_ratio(own_servo, own_floor, exposure=exposure)
    h_ratio, h_lo, h_hi = rate_ratio(host["count"], floor["host_gaps"],
                                     exposure=exposure)
    if hi <= FLOOR_RATIO_TARGET:
        whose = ("the machine's: the servo stalls no more often than the bare loop beside it "
                 f"(95 % interval of the rate ratio {lo:.2f} .. {hi:.2f}, within "
                 f"{FLOOR_RATIO_TARGET:g})")
    elif lo > FLOOR_RATIO_TARGET:
        whose = ("the code's: the servo stalls more often than the bare loop beside it "
                 f"(95 % interval {lo:.2f} .. {hi:.2f}, above {FLOOR_RATIO_TARGET:g})")
    else:
        whose = (f"undecided: the 95 % interval {lo:.2f} .. {hi:.2f} straddles "
                 f"{FLOOR_RATIO_TARGET:g} (a longer soak narrows it)")
    floor_noisy = floor["stalls_over_1ms"] / f_ticks * 1000 * 60
    return {
        "missed_per_1000_ticks": {"servo": 1000 * m_servo, "floor": 1000 * m_floor},
        "missed_ratio": missed_ratio,
        "outside_host_gaps": {
            "missed_per_1000_ticks": {"servo": 1000 * own_servo / servo_ticks,
                                      "floor": 1000 * own_floor / f_ticks},
            "missed_ratio": own_ratio,
            "interval_95": {"low": own_lo, "high": own_hi, "note": "each deadline a Poisson "
                            "event: narrower than the truth (they come a few to a stall)"}},
        "host_gaps": {"gap_ns": HOST_GAP_NS,
                      "per_minute": {"servo": host["count"] / servo_ticks * 60_000,
                                     "floor": floor["host_gaps"] / f_ticks * 60_000},
                      "rate_ratio": {"ratio": h_ratio, "low": h_lo, "high": h_hi,
                                     "confidence": 0.95}},
        "missed_ratio_target": FLOOR_RATIO_TARGET,
        "missed_target_judged": "outside the host's gaps",
        "missed_target_met": (own_ratio is not None and own_ratio <= FLOOR_RATIO_TARGET)
        or (own_servo == 0),
        "stalls_per_minute": {"servo": stalls / servo_ticks * 1000 * 60,
                              "floor": floor_noisy},
        "stall_rate_ratio": {"ratio": ratio, "low": lo, "high": hi, "confidence": 0.95},
        "whose": whose,
    }


def _tracking(reps: list[dict]) -> dict:
    done = [r for r in reps if r["exit_code"] == 0 and not r.get("stopped")
            and r.get("tracking_rms_m") is not None]
    out = {"limit_pct": DRIFT_PCT, "complete_repetitions": len(done),
           "rms_m": [r["tracking_rms_m"] for r in done],
           "max_m": [r["tracking_max_m"] for r in done]}
    if len(done) < 2:
        out["verdict"] = "not measured (fewer than two complete repetitions)"
        return out
    first, last = done[0]["tracking_rms_m"], done[-1]["tracking_rms_m"]
    change = 100.0 * (last - first) / first if first else math.inf
    out.update(first_rms_m=first, last_rms_m=last, change_pct=change,
               spread_pct=100.0 * (max(out["rms_m"]) - min(out["rms_m"])) / first
               if first else None,
               verdict="no drift" if abs(change) <= DRIFT_PCT else "DRIFT")
    return out


def _resources(series: np.ndarray, reps: list[dict]) -> dict:
    """Both processes' RSS and descriptors (and the PC's malloc in use), judged on the
    samples at rest (one after each repetition: the same phase each time), else - fewer than
    two after the first minute - on the interval ends'."""
    t = series["end_s"]
    rest = [r["rest"] for r in reps if r.get("rest")]
    rest_t = np.array([x["t_s"] for x in rest], dtype=float)

    def judged(key: str) -> tuple[dict | None, str]:
        v = np.array([-1 if x.get(key) is None else x[key] for x in rest], dtype=float)
        g = growth(rest_t, v) if len(rest) else None
        if g is not None:
            return g, "at rest"
        return growth(t, series[key]), "interval ends"

    out = {}
    for who in ("dsp", "pc"):
        rss, basis = judged(f"{who}_rss_b")
        fds, _ = judged(f"{who}_fds")
        cpu = series[f"{who}_cpu_s"]
        ok = cpu >= 0
        share = (float((cpu[ok][-1] - cpu[ok][0]) / (t[ok][-1] - t[ok][0]))
                 if ok.sum() >= 2 and t[ok][-1] > t[ok][0] else None)
        out[who] = {"rss": rss_verdict(rss), "rss_growth": rss, "fds": fd_verdict(fds),
                    "cpu_share": share, "sampled": basis}
    heap, _ = judged("pc_heap_b")
    out["pc"]["heap_in_use"] = rss_verdict(heap)
    out["pc"]["heap_growth"] = heap
    return out


def _events(aggregate) -> dict:
    ev = aggregate.stall_events()
    period = aggregate.period_ns
    items = [{"t_s": float(e["t_s"]), "tick": int(e["tick"]),
              "stall_ms": float(e["lateness_ns"]) / 1e6, "missed": int(e["missed"]),
              "host_pause_ms": float(e["host_paused_ns"]) / 1e6,
              "state": ServoState(int(e["state"])).name, "repetition": int(e["repetition"]),
              "error_before_um": float(e["error_before_m"]) * 1e6,
              "error_after_um": float(e["error_after_m"]) * 1e6,
              "cost_um": float(e["error_after_m"] - e["error_before_m"]) * 1e6}
             for e in ev]
    return {"count": aggregate.n_events + aggregate.events_dropped,
            "kept": len(items), "dropped": aggregate.events_dropped,
            "period_ns": period, "cost_window_s": aggregate.cost_rows * period * 1e-9,
            "list": items}


def _merged_pc(reps: list[dict]) -> dict:
    lost = sum(r.get("telemetry_lost", 0) for r in reps)
    read = sum(r.get("telemetry_read", 0) for r in reps)
    cyc = [r.get("pc_cycle_ns") or {} for r in reps]
    return {"telemetry_read": read, "telemetry_lost": lost,
            "cycle_ns_p50_by_repetition": [c.get("p50") for c in cyc],
            "cycle_ns_p99_max": max([c.get("p99") or 0 for c in cyc], default=None),
            "cycle_ns_max": max([c.get("max") or 0 for c in cyc], default=None),
            "cpu_share_by_repetition": [r.get("pc_cpu_share") for r in reps]}


def soak_summary(*, config, trajectory, settings, aggregate, repetitions, floors,
                 dsp_timing, outcome: str, started: float, stopped: bool, wall_s: float,
                 faults_between: list | None = None, floor_row=None) -> dict:
    """soak.json's contents (plain values: the caller makes them JSON-safe).
    ``repetitions``: each repetition's record (``SoakAggregate.end_repetition``'s, with its
    ``rest`` sample), in order; ``floors``: the FloorBlocks.
    ``faults_between``: [{"after": phase, "at_s"}] each FAULT the DSP was found in between
    repetitions (cleared with STOP; it makes the soak not clean); ``floor_row``: the floor
    blocks' histograms merged (a recorder row, None if the tool gave none)."""
    faults_between = list(faults_between or ())
    a = aggregate
    reps = list(repetitions)
    held = [{"index": r["index"], "outcome": r["outcome"], "state": r["state"],
             "faults": r["faults"]} for r in reps if r["exit_code"] != 0 and not r["stopped"]]
    series = a.series.rows if a else np.zeros(0, [(n, d) for n, d, _ in FIELDS])
    floor = _floor_block(floors, settings.cyclictest, floor_row)
    ticks = a.ticks if a else 0
    timing = {"ticks": ticks, "missed_deadlines": a.overruns if a else 0,
              "stalls_over_1ms": a.stalls if a else 0,
              "stalls_over_10ms": at_least(a.total["lateness_raw_ns"], 10_000_000) if a else 0,
              "fifo_level_min": a.fifo_min if a else None,
              "host_gaps": {"gap_ns": HOST_GAP_NS, "count": a.host_gaps if a else 0,
                            "missed": a.host_missed if a else 0,
                            "with_steal": a.host_gaps_stolen if a else 0}}
    for name in HISTOGRAMS:
        timing[name] = quantiles_of(a.total[name]) if a else None
    timing["events"] = _events(a) if a else None
    timing["dsp"] = dsp_timing
    done = [r for r in reps if r["exit_code"] == 0 and not r["stopped"]]
    exit_code = 0 if (outcome == "done" and not held and not faults_between and reps
                      and not stopped) else 1
    return {
        "soak_version": SOAK_VERSION,
        "soak": {"trajectory": trajectory.name, "plant": settings.plant, "log": settings.log,
                 "duration_s": settings.duration_s, "wall_s": wall_s,
                 "started_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(started)),
                 "outcome": outcome, "stopped_on_request": stopped, "exit_code": exit_code,
                 "interval_s": settings.interval_s * 2 ** (a.series.merges if a else 0),
                 "period_ns": config.dsp.period_ns, "floor_share": settings.floor_share,
                 "design": DESIGN},
        "machine": {"cpus": os.cpu_count(), "loadavg_end": list(os.getloadavg())},
        "repetitions": {"count": len(reps), "complete": len(done), "held_or_faulted": held,
                        "faults_between": faults_between, "list": reps},
        "timing": timing,
        "floor": floor,
        "versus_floor": _versus_floor(ticks, timing["missed_deadlines"],
                                      timing["stalls_over_1ms"], floor, timing["host_gaps"]),
        "pc": _merged_pc(reps),
        "resources": _resources(series, reps),
        "tracking": _tracking(reps),
        "series": {name: series[name].tolist() for name, _, _ in FIELDS},
        "definitions": {"lateness_ns": "wake-up minus deadline, ns, corrected for coordinated "
                                       "omission (a stall of L also counts L - kP for each "
                                       "deadline k it skipped)",
                        "lateness_raw_ns": "the same as logged, one value a tick served",
                        "stall": "a wake-up >= 1 ms late",
                        "tracking": "true_l - l_d over the track phase, RMS over ticks and "
                                    "legs, and max, m",
                        "cost_um": "worst tracking error in the window after the stall "
                                   "minus the worst in the window before, um",
                        "no growth": "RSS rose by at most 2 MB an hour after the first "
                                     "minute (2 MB allowed for shorter soaks); descriptors "
                                     "not at all; judged on the samples at rest (after "
                                     "each repetition)",
                        "no drift": f"the last complete repetition's tracking RMS within "
                                    f"{DRIFT_PCT:g} % of the first's"},
    }
