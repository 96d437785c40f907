"""The table printed at the end of spm run / spm sim: the report's figures in display units."""

from __future__ import annotations

import io

import numpy as np
from rich.console import Console

from pc_host.report import compute_report
from pc_host.run import RunResult, render_summary
from tests.pc_host.report.synthetic import N_APPROACH, TRACK_TICKS, synthetic_run


def _text(report, result, config=None, faults=(), whole=True) -> str:
    console = Console(file=io.StringIO(), width=120, color_system=None)
    console.print(render_summary(report, result, config, faults, whole))
    return console.file.getvalue()


def test_the_summary_shows_errors_in_um_and_mdeg_and_the_floor(config, tmp_path):
    err = np.zeros((N_APPROACH + TRACK_TICKS, 6))
    err[:, 2] = 25e-6                          # z 25 um off, everywhere
    err[:, 5] = np.deg2rad(3e-3)               # gamma 3 mdeg off
    dsp = {"ticks": 5000, "overruns": 7, "floor": {
        "ticks": 1000, "overruns": 3, "gaps_over_1ms": 2, "lateness_ns": {"max": 4_200_000}}}
    run = synthetic_run(config, pose_error_true=err, pose_error_enc=err,
                        meta={"mode": "realtime", "timing": {"dsp": dsp}})
    text = _text(compute_report(run), RunResult(tmp_path, 0, "done"))
    assert "synthetic - realtime, default plant - completed" in text
    z = next(line for line in text.splitlines() if line.startswith(("│ z ", "| z ")))
    assert z.count("25.00") == 4 and "um" in z              # RMS and max, true and encoders
    g = next(line for line in text.splitlines() if "gamma" in line)
    assert g.count("3.00") == 4 and "mdeg" in g
    assert "leg 1" in text and "leg 6" in text
    assert "the DSP loop missed 7 deadlines in 5000 ticks; a bare loop 3 in 1000" in text
    assert "worst 4.20 ms" in text
    assert "real-time settings" not in text      # none refused: nothing said


def test_the_summary_names_the_real_time_settings_the_dsp_was_refused(config, tmp_path):
    refused = ["SCHED_FIFO 20 (Operation not permitted)", "mlockall (Cannot allocate memory)"]
    dsp = {"ticks": 10, "overruns": 0, "floor": None,
           "realtime": {"refused": refused, "cpu_latency_us": None}}
    run = synthetic_run(config, meta={"mode": "realtime", "timing": {"dsp": dsp}})
    text = " ".join(_text(compute_report(run), RunResult(tmp_path, 0, "done")).split())
    assert ("the DSP ran without these real-time settings (not permitted here): SCHED_FIFO 20 "
            "(Operation not permitted); mlockall (Cannot allocate memory)") in text


def test_a_run_that_did_not_complete_says_why_and_lockstep_shows_no_lateness(config, tmp_path):
    run = synthetic_run(config, meta={"mode": "lockstep", "timing": {"wall_s": 0.5}})
    text = _text(compute_report(run), RunResult(tmp_path, 1, "the DSP went to HOLD"))
    assert "NOT completed: the DSP went to HOLD" in text
    assert "lock-step (virtual time)" in text and "lateness" not in text
    assert "ticks/s of wall time" in text


def test_each_force_is_read_against_its_limit_and_what_is_over_is_said(config, tmp_path):
    """246 N RMS on leg 3 against the rated 240 N: flagged in its cell and in a line."""
    u = np.full((N_APPROACH + TRACK_TICKS, 6), 100.0)
    u[:, 2] = 246.0
    run = synthetic_run(config, u_n=u, meta={"mode": "lockstep", "timing": {"wall_s": 1}})
    text = _text(compute_report(run), RunResult(tmp_path, 0, "done"), config)
    assert "peak 720" in text and "rated 240" in text and "count 2.08" in text
    leg3 = next(line for line in text.splitlines() if "leg 3" in line)
    assert leg3.count("!") == 1 and leg3.count("246 !") == 1    # the RMS; the peak < 720
    assert "over: RMS force above the rated 240 N on leg 3 246 N" in text
    assert "peak force above" not in text
    within = synthetic_run(config, u_n=np.full_like(u, 100.0),
                           meta={"mode": "lockstep", "timing": {"wall_s": 1}})
    text = _text(compute_report(within), RunResult(tmp_path, 0, "done"), config)
    assert "within: every leg's peak force at most the drive's 720 N and its RMS at most " \
           "the rated 240 N" in text and "!" not in text


def test_a_warning_is_not_shown_as_a_fault(config, tmp_path):
    run = synthetic_run(config, meta={"mode": "lockstep", "timing": {"wall_s": 1}})
    report = compute_report(run)
    text = _text(report, RunResult(tmp_path, 0, "done"), config, ["MODEL_STALE"])
    assert "faults: none; warnings (latched, the servo went on): MODEL_STALE" in text
    text = _text(report, RunResult(tmp_path, 1, "FAULT"), config,
                 ["SATURATION", "MODEL_STALE"])
    assert "faults: SATURATION; warnings (latched, the servo went on): MODEL_STALE" in text


def test_a_run_stopped_before_tracking_shows_the_phase_it_ran_not_dashes(config, tmp_path):
    err = np.zeros((N_APPROACH // 2, 6))
    err[:, 2] = 25e-6
    run = synthetic_run(config, pose_error_true=err, pose_error_enc=err, n=N_APPROACH // 2,
                        meta={"mode": "lockstep", "timing": {"wall_s": 1}})
    text = _text(compute_report(run), RunResult(tmp_path, 1, "stopped on request"), config)
    assert "the run stopped in the approach, before it tracked: the figures are the " \
           "approach's" in text and "pose error over the approach" in text
    z = next(line for line in text.splitlines() if line.startswith(("│ z ", "| z ")))
    assert z.count("25.00") == 4


def test_the_nominal_plants_figures_stand_beside_a_trajectory_they_were_measured_for(
        config, tmp_path):
    report = compute_report(synthetic_run(config, meta={"mode": "lockstep",
                                                        "timing": {"wall_s": 1}}))
    assert "nominal plant RMS" not in _text(report, RunResult(tmp_path, 0, "done"))
    report["run"]["trajectory"] = "paper"
    text = _text(report, RunResult(tmp_path, 0, "done"))
    z = next(line for line in text.splitlines() if line.startswith(("│ z ", "| z ")))
    assert "nominal plant RMS" in text and "15.94" in z
    part = _text(report, RunResult(tmp_path, 0, "done"), whole=False)   # --duration, --step
    assert "nominal plant" not in part


def test_a_run_stopped_before_any_motion_shows_no_table(config, tmp_path):
    run = synthetic_run(config, n=N_APPROACH // 2, meta={
        "mode": "lockstep", "timing": {"wall_s": 1},
        "phases": {"approach": [10_000, 10_099], "track": [10_100, 11_000]}})
    text = _text(compute_report(run), RunResult(tmp_path, 1, "stopped on request"), config)
    assert "no figures: the run stopped before any motion" in text
    assert "pose error" not in text and "legs" not in text and " - " not in text.split(
        "\n", 1)[1]


def test_each_legs_length_is_read_against_the_stroke(config, tmp_path):
    report = compute_report(synthetic_run(config, meta={"mode": "lockstep",
                                                        "timing": {"wall_s": 1}}))
    lo, hi = report["leg_length_min_m"], report["leg_length_max_m"]
    assert all(0.51 < a <= b < 0.71 for a, b in zip(lo, hi))     # the synthetic path's legs
    text = _text(report, RunResult(tmp_path, 0, "done"), config)
    assert "to stroke mm" in text and "beyond the stroke" not in text
    report["leg_length_min_m"][1] = 0.52
    report["leg_length_max_m"][1] = 0.71                          # exactly at the end: not over
    text = _text(report, RunResult(tmp_path, 0, "done"), config)
    leg2 = next(line for line in text.splitlines() if "leg 2" in line)
    assert "!" not in leg2 and leg2.rstrip(" │|").endswith("0.0")
    report["leg_length_max_m"][1] = 0.7101                        # just over: flagged
    text = _text(report, RunResult(tmp_path, 0, "done"), config)
    leg2 = next(line for line in text.splitlines() if "leg 2" in line)
    assert leg2.count("!") == 1 and "-0.1 !" in leg2
    assert "over: a leg beyond the stroke 0.51..0.71 m: leg 2 0.5200..0.7101 m" in text


def test_a_figure_exactly_at_its_limit_is_not_over(config, tmp_path):
    """The boundaries: RMS exactly the rated 240 N and peak exactly the drive's 720 N are
    within (the limits are what the drive may do); a hair above is over."""
    u = np.full((N_APPROACH + TRACK_TICKS, 6), 100.0)
    u[:, 2], u[:, 3] = 240.0, 720.0
    run = synthetic_run(config, u_n=u, meta={"mode": "lockstep", "timing": {"wall_s": 1}})
    text = _text(compute_report(run), RunResult(tmp_path, 0, "done"), config)
    leg3 = next(line for line in text.splitlines() if "leg 3" in line)
    leg4 = next(line for line in text.splitlines() if "leg 4" in line)
    assert "!" not in leg3
    assert leg4.count("!") == 1 and "720 !" in leg4        # its RMS 720 > 240; its peak not
    assert "over: RMS force above the rated 240 N on leg 4 720 N" in text
    assert "peak force above" not in text
    u[:, 2] = 240.001
    run = synthetic_run(config, u_n=u, meta={"mode": "lockstep", "timing": {"wall_s": 1}})
    text = _text(compute_report(run), RunResult(tmp_path, 0, "done"), config)
    assert "on leg 3 240 N, leg 4 720 N" in text


def test_host_pauses_are_said_and_a_run_without_any_says_nothing_of_them(config, tmp_path):
    dsp = {"ticks": 5000, "overruns": 107, "floor": None,
           "host_pauses": {"count": 2, "paused_ns": 200_000_000, "longest_ns": 101_000_000,
                           "measured": True}}
    run = synthetic_run(config, meta={"mode": "realtime", "timing": {"dsp": dsp}})
    text = " ".join(_text(compute_report(run), RunResult(tmp_path, 0, "done")).split())
    assert ("host pauses: 2 (200 ms in all, the longest 101 ms): the VM's host stole the "
            "DSP's CPU and the emulated machine paused with it") in text
    dsp["host_pauses"] = {"count": 0, "paused_ns": 0, "longest_ns": 0, "measured": True}
    text = _text(compute_report(run), RunResult(tmp_path, 0, "done"))
    assert "host pauses" not in text
