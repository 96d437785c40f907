"""The table printed at the end of spm run / spm sim: the report's figures in display units."""

from __future__ import annotations

import io

import numpy as np
from rich.console import Console

from pc_host.report import compute_report
from pc_host.run import RunResult, render_summary
from tests.pc_host.report.synthetic import N_APPROACH, TRACK_TICKS, synthetic_run


def _text(report, result) -> str:
    console = Console(file=io.StringIO(), width=120, color_system=None)
    console.print(render_summary(report, result))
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
