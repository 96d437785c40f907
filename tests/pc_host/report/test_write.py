"""write_report on a run folder: report.json and the PNG figures beside the log."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from pc_host.report import (
    FIGURES,
    REPORT_FILE,
    NothingToReport,
    compute_report,
    write_figures,
    write_report,
)
from pc_host.runlog import RunLog, load_run
from tests.pc_host.report.synthetic import synthetic_run

PNG = b"\x89PNG\r\n\x1a\n"


def logged(tmp_path, config, **kwargs):
    """A synthetic run written through RunLog in row batches, as a host would."""
    run = synthetic_run(config, **kwargs)
    log = RunLog(tmp_path / "run", config, chunk_rows=128)
    for a in range(0, len(run.telemetry), 50):
        log.telemetry(run.telemetry[a:a + 50])
    log.close(run.meta)
    return tmp_path / "run"


def test_write_report_writes_the_json_and_every_figure(tmp_path, config):
    s = np.full((1000, 6), 0.01)
    u = 150.0 + 50.0 * np.sin(np.arange(1000) * 0.05)[:, None] * np.ones(6)
    folder = logged(tmp_path, config, s_mps=s, u_n=u)
    report = write_report(folder)
    assert report["figures"] == list(FIGURES)
    on_disk = json.loads((folder / REPORT_FILE).read_text())
    assert on_disk == report
    assert on_disk["force_peak_n"] == report["force_peak_n"]
    for name in FIGURES:
        data = (folder / name).read_bytes()
        assert data[:8] == PNG and len(data) > 10_000, name


def test_write_figures_returns_the_paths_in_order(tmp_path, config):
    run = load_run(logged(tmp_path, config))
    out = tmp_path / "figs"
    out.mkdir()
    paths = write_figures(run, compute_report(run), out)
    assert [p.name for p in paths] == list(FIGURES)
    assert all(p.parent == out and p.stat().st_size > 0 for p in paths)


def test_a_report_without_figures(tmp_path, config):
    folder = logged(tmp_path, config)
    assert write_report(folder, figures=False)["figures"] == []
    assert not any((folder / name).exists() for name in FIGURES)


def test_importing_the_report_leaves_matplotlib_out(repo_root):
    """The CLI imports pc_host.report at start-up: matplotlib only when figures are drawn."""
    code = "import sys, pc_host.report; print('matplotlib' in sys.modules)"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=repo_root, env={**os.environ, "PYTHONPATH": str(repo_root)},
                          timeout=120)
    assert done.stdout.strip() == "False", done.stderr


def test_a_run_stopped_before_any_motion_gets_no_report_and_says_so(tmp_path, config):
    """Stopped between "DSP ready" and the motion: its IDLE ticks are of no phase. Nothing
    is written (no report of dashes), the folder keeps its log; one tick of a phase is a
    report (the boundary)."""
    phases = {"approach": [10_000, 10_099], "track": [10_100, 11_000]}
    folder = logged(tmp_path, config, n=50, meta={"phases": phases})
    with pytest.raises(NothingToReport, match=r"stopped before any motion \(50 ticks logged, "
                                              r"none of a phase\)"):
        write_report(folder)
    assert sorted(p.name for p in folder.iterdir()) == ["config.toml", "dynamics.npy",
                                                         "run.json", "telemetry.npy"]
    phases["approach"][0] = 49                 # the last tick logged is the approach's first
    (folder / "run.json").write_text(json.dumps({**load_run(folder).meta, "phases": phases}))
    assert write_report(folder, figures=False)["phases"]["approach"]["ticks"] == 1
