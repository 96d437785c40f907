"""Long trajectories: the check in chunks finds exactly what it finds in one piece, and shows
its progress on a terminal only."""

from __future__ import annotations

import argparse
import io

import numpy as np
import pytest

from pc_host.cli import _check_cmd
from pc_host.cli._console import CliConsole
from pc_host.feasibility import check_samples, check_trajectory
from pc_host.trajectory import (
    PaperSmoothTrajectory,
    PaperTrajectory,
    TrajectorySample,
    load_trajectory,
    sample_uniform,
)
from shared.config import load_config

HEAVY_AND_SHORT = ["platform.mass_kg=250", "geometry.leg_length_max_m=0.64"]


@pytest.mark.parametrize("traj", [PaperTrajectory(), PaperSmoothTrajectory()],
                         ids=["paper", "paper-smooth"])
@pytest.mark.parametrize("chunk", [200, 997, 12001])
def test_chunks_find_what_one_piece_finds(traj, chunk):
    """The worst samples lie late (forces and acceleration near 11.5-12 s, in the last
    chunks); a chunk of 200 puts the paper's first step (0.199 -> 0.2 s) across a boundary,
    one of 12001 its second (12 -> 12.001 s)."""
    c = load_config(overrides=HEAVY_AND_SHORT)
    whole = check_trajectory(c, traj, chunk_samples=10**6)
    parts = check_trajectory(c, traj, chunk_samples=chunk)
    assert parts == whole
    assert len(whole.violations) == 3
    if chunk < 12001:                       # the worst force lies in the last quarter
        chunks = -(-whole.samples // chunk)
        peak = next(f for f in whole.findings if f.quantity == "peak leg force")
        assert round(peak.t_s * 1000) // chunk >= 0.75 * chunks
    if isinstance(traj, PaperTrajectory):
        assert len(whole.notes) == 2 and "12.0000 and 12.0010 s" in whole.notes[1]


def test_check_samples_in_chunks_finds_what_one_piece_finds():
    c = load_config(overrides=HEAVY_AND_SHORT)
    sample = sample_uniform(PaperTrajectory(), 1000.0)
    assert check_samples(c, sample, chunk_samples=313) == check_samples(c, sample)


def test_the_first_nan_wins_across_chunks(config):
    """A NaN in one chunk is not hidden by a finite worst value or a NaN in a later one."""
    t = np.arange(5) * 1e-3
    rate = np.zeros((5, 6))
    rate[1, 0], rate[3, 2], rate[4, 1] = np.nan, 0.5, np.nan
    sample = TrajectorySample(t, np.zeros((5, 6)), rate, np.zeros((5, 6)))
    for chunk in (1, 2, 5):
        speed = next(f for f in check_samples(config, sample, chunk_samples=chunk).findings
                     if f.quantity == "peak leg speed")
        assert speed.violated and np.isnan(speed.value) and speed.t_s == 0.001


def test_a_chunk_size_below_1_is_refused(config):
    with pytest.raises(ValueError, match="chunk_samples: found 0, expected an integer >= 1"):
        check_trajectory(config, PaperTrajectory(), chunk_samples=0)


def test_progress_counts_every_sample_once(config):
    calls = []
    report = check_trajectory(config, PaperTrajectory(), chunk_samples=5000,
                              progress=lambda done, total: calls.append((done, total)))
    assert (report.samples, report.feature_samples) == (13001, 0)   # 0.2, 12 s on the grid
    assert calls == [(5000, 13001), (10000, 13001), (13001, 13001)]


def test_progress_counts_the_feature_instants_after_the_grid(config):
    calls = []
    traj = load_trajectory("ptp:z=10mm,T=0.0105")
    report = check_trajectory(config, traj, progress=lambda *a: calls.append(a))
    assert (report.samples, report.feature_samples) == (12, 65)   # less 0 and the end
    assert calls == [(12, 77), (77, 77)]


def _run_check(errors, monkeypatch, least: int) -> str:
    monkeypatch.setattr(_check_cmd, "PROGRESS_MIN_SAMPLES", least)
    args = argparse.Namespace(config=None, overrides=[], trajectory="paper-smooth",
                              rate_hz=None)
    out = io.StringIO()
    assert _check_cmd.run(args, CliConsole(file=out, width=100), errors) == 0
    return out.getvalue()


def test_a_long_check_shows_a_transient_bar_on_a_terminal(monkeypatch):
    err = io.StringIO()
    out = _run_check(CliConsole(file=err, force_terminal=True, width=100), monkeypatch, 1)
    assert "checking" in err.getvalue() and "13001/13001" in err.getvalue()
    assert "checking" not in out and out.rstrip().endswith("conditioning limits")


@pytest.mark.parametrize(("terminal", "least"), [(False, 1), (True, 13006)])
def test_no_bar_off_a_terminal_or_for_short_work(monkeypatch, terminal, least):
    err = io.StringIO()
    _run_check(CliConsole(file=err, force_terminal=terminal, width=100), monkeypatch, least)
    assert err.getvalue() == ""


def test_chunked_figures_match_a_direct_computation(config, kin):
    """Independent of the tally: the extremes straight from numpy over the whole grid."""
    sample = sample_uniform(PaperSmoothTrajectory(), 1000.0)
    _, ld, _ = kin.leg_motion(sample.pose, sample.pose_rate, sample.pose_acc)
    speed = next(f for f in check_trajectory(config, PaperSmoothTrajectory(), chunk_samples=777)
                 .findings if f.quantity == "peak leg speed")
    k, leg = np.unravel_index(np.argmax(np.abs(ld)), ld.shape)
    assert (speed.value, speed.t_s, speed.leg) == (abs(ld[k, leg]), sample.t_s[k], leg + 1)
