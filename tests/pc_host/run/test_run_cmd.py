"""``spm run`` and ``spm sim`` end to end: the run folder, the report, exit codes, Ctrl-C,
refusals; nothing left behind (tests/leaks.py checks processes and segments as well)."""

from __future__ import annotations

import json
import os
import re
import signal
import time

import numpy as np
import pytest

from pc_host.runlog import load_run
from shared.dpram import pid_alive, segment_path
from tests.processes import finished, free_port, kill, spawn_cli, wait_for_line

RUN_TIMEOUT_S = 180.0          # DSP start-up (imports, warm-up) and the run, loaded machine
SHORT = "ptp:z=5mm,T=0.5"
FIGURES = ("fig3_perturbation.png", "fig4_tracking.png", "fig5_sliding.png",
           "fig6_force.png", "timing.png")


def _sets(instance: str) -> list[str]:
    return ["--set", f"dpram.instance='{instance}'", "--set", "host.settle_s=0.1",
            "--set", f"telemetry.port={free_port()}"]


def _assert_sane_report(folder, mode: str) -> dict:
    report = json.loads((folder / "report.json").read_text())
    assert report["run"]["mode"] == mode
    assert report["run"]["exit_code"] == 0
    for key in ("pose_error_rms", "pose_error_max"):
        for source in ("true", "encoder"):
            values = np.array(report[key][source])
            assert values.shape == (6,) and np.all(np.isfinite(values)), (key, source)
    # A 5 mm move in z: errors of um, far below the move; the force near the weight's share.
    assert max(report["pose_error_max"]["true"][:3]) < 1e-3
    assert min(report["sliding_inside_boundary_fraction_after_transient"]) > 0.99
    assert 100 < min(report["force_peak_n"]) and max(report["force_peak_n"]) < 720
    for name in FIGURES:
        data = (folder / name).read_bytes()
        assert data.startswith(b"\x89PNG") and len(data) > 10_000, name
    run = load_run(folder)
    assert run.meta["exit_code"] == 0 and run.meta["phases"]["track"]
    assert len(run.telemetry) == report["timing"]["ticks"] > 1000
    return report


def test_spm_sim_runs_a_trajectory_into_a_run_folder_with_its_report(tmp_path):
    folder = tmp_path / "sim"
    p = spawn_cli("sim", "--trajectory", SHORT, "--out", str(folder), *_sets("sim-e2e"))
    code, out, err = finished(p, RUN_TIMEOUT_S)
    assert code == 0, out + err
    assert f"run folder: {folder}" in out and "completed" in out
    _assert_sane_report(folder, "lockstep")


@pytest.mark.slow
def test_spm_run_both_processes_to_the_end_and_nothing_left(tmp_path):
    instance, folder = f"run-e2e-{os.getpid()}", tmp_path / "rt"
    p = spawn_cli("run", "--trajectory", SHORT, "--out", str(folder), *_sets(instance))
    code, out, err = finished(p, RUN_TIMEOUT_S)
    assert code == 0, out + err
    report = _assert_sane_report(folder, "realtime")
    assert report["timing"]["lateness_ns"]["count"] > 1000
    assert "servo:" in (folder / "dsp.log").read_text()    # the DSP's own timing summary
    assert not os.path.exists(segment_path(instance))


@pytest.mark.slow
def test_ctrl_c_in_the_middle_of_a_run_stops_at_rest_and_leaves_nothing(tmp_path):
    instance, folder = f"run-int-{os.getpid()}", tmp_path / "rt"
    p = spawn_cli("run", "--trajectory", "ptp:z=5mm,T=20", "--out", str(folder),
                  *_sets(instance))
    try:
        wait_for_line(p.stdout, "running ptp", RUN_TIMEOUT_S)
        p.send_signal(signal.SIGINT)
        code, out, err = finished(p, 60.0)
    finally:
        kill(p)
    assert code == 130, out + err                 # interrupted (pc_host.cli._signals)
    assert "stopping: SIGINT received" in err
    meta = json.loads((folder / "run.json").read_text())
    assert meta["outcome"].startswith("stopped on request")
    assert meta["state"] == "IDLE"                # at rest, amplifiers off, when it ended
    assert meta["log"]["complete"] is True
    assert (folder / "report.json").exists()      # what was recorded is still reported
    assert not os.path.exists(segment_path(instance))


def test_ctrl_c_between_dsp_ready_and_the_motion_writes_no_empty_report(tmp_path):
    """Stopped as soon as the DSP is ready, no report of dashes is ever written: where the
    signal lands decides which of three ends it is - before the motion was started (no
    folder kept, said), after it was started but before a tick of a phase (the folder keeps
    the log and the stop in run.json, no report, said), or in the approach (a report of the
    ticks that moved)."""
    instance, folder = f"run-rdy-{os.getpid()}", tmp_path / "rt"
    p = spawn_cli("run", "--trajectory", "ptp:z=5mm,T=20", "--out", str(folder),
                  *_sets(instance))
    try:
        wait_for_line(p.stdout, "DSP ready", RUN_TIMEOUT_S)
        p.send_signal(signal.SIGINT)
        code, out, err = finished(p, 60.0)
    finally:
        kill(p)
    assert code == 130, out + err
    flat = " ".join(err.split())
    assert not os.path.exists(segment_path(instance))
    if not folder.exists():
        assert "stopped on request before the motion; nothing was recorded: no run folder " \
               "kept" in flat
        return
    meta = json.loads((folder / "run.json").read_text())
    assert meta["outcome"].startswith("stopped on request") and meta["log"]["complete"]
    assert (folder / "telemetry.npy").exists()
    if (folder / "report.json").exists():
        report = json.loads((folder / "report.json").read_text())
        assert report["ticks"] or any(v["ticks"] for v in report["phases"].values())
    else:
        assert "no report: the run stopped before any motion" in flat
        assert "could not be written" not in err and "pose error" not in out
        assert not any((folder / name).exists() for name in FIGURES)


def test_an_infeasible_trajectory_starts_nothing_and_writes_no_folder(tmp_path):
    folder = tmp_path / "never"
    p = spawn_cli("run", "--trajectory", "ptp:z=500mm,T=1", "--out", str(folder),
                  *_sets(f"run-bad-{os.getpid()}"))
    code, out, err = finished(p, 60.0)
    assert code == 1 and "violation" in err and "nothing was moved" in err
    assert not folder.exists()


def test_an_out_folder_that_holds_a_run_is_refused(tmp_path):
    (tmp_path / "old.txt").write_text("an earlier run")
    p = spawn_cli("sim", "--trajectory", SHORT, "--out", str(tmp_path))
    code, out, err = finished(p, 60.0)
    assert code == 2 and "--out" in err and "not empty" in err
    assert sorted(x.name for x in tmp_path.iterdir()) == ["old.txt"]


@pytest.mark.slow
def test_a_killed_launcher_leaves_no_dsp_behind(tmp_path):
    """SIGKILL to spm run mid-run (no clean-up of its own): the DSP sees its launcher and its
    PC gone and stops by itself, removing its segment ([supervisor] orphan_timeout_s)."""
    instance, folder = f"run-kill-{os.getpid()}", tmp_path / "rt"
    p = spawn_cli("run", "--trajectory", "ptp:z=5mm,T=20", "--out", str(folder),
                  *_sets(instance), "--set", "supervisor.orphan_timeout_s=1.0")
    dsp_pid = None
    try:
        wait_for_line(p.stdout, "running ptp", RUN_TIMEOUT_S)
        dsp_pid = int(re.search(r"ready \(pid (\d+)", (folder / "dsp.log").read_text())[1])
        p.kill()
        p.wait(10)
        end = time.monotonic() + 20.0          # heartbeat 1 s + orphan 1 s + the stop: < 10 s
        while pid_alive(dsp_pid) and time.monotonic() < end:
            time.sleep(0.1)
        assert not pid_alive(dsp_pid), "the DSP outlived its killed launcher"
        assert not os.path.exists(segment_path(instance))
        assert "stopping by itself" in (folder / "dsp.log").read_text()
    finally:
        kill(p)
        if dsp_pid is not None and pid_alive(dsp_pid) and \
                str(folder) in open(f"/proc/{dsp_pid}/cmdline").read():   # ours, surely
            os.kill(dsp_pid, signal.SIGKILL)
