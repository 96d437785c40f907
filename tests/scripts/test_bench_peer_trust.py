"""scripts/bench_peer_trust.py in short, on real processes (the fault suite's corrupted live
segment and runs in a row on one DSP): the outcome only, the figures are the script's."""

from __future__ import annotations

import os

import pytest

from shared.dpram import SHM_DIR
from tests.scripts.conftest import script_module

TIMEOUT_S = 600         # a DSP's start, spm pc's and its approach, the stop; loaded machine


@pytest.fixture(scope="module")
def trust(repo_root):
    with script_module(repo_root / "scripts" / "bench_peer_trust.py") as module:
        yield module


def _left() -> list[str]:
    return [n for n in os.listdir(SHM_DIR) if f"bench-trust-{os.getpid()}" in n
            or f"bench-runs-{os.getpid()}" in n]


@pytest.mark.slow
@pytest.mark.timeout(TIMEOUT_S)
@pytest.mark.parametrize("whole", [False, True], ids=["pc-blocks", "whole-segment"])
def test_random_bytes_over_a_live_segment_end_in_peer_corrupt_and_a_controlled_stop(
        trust, tmp_path, whole):
    """PEER_CORRUPT in the DSP's fault word, STOPPING, the drives off, spm dsp exits 1 naming
    it, no traceback, its segment removed. A run the loaded machine ended before the write
    is tried again (as the script does), at most twice."""
    for attempt in range(3):
        r = trust.corrupt_trial(100 * attempt, whole, tmp_path)
        if "setup" not in r:
            break
    assert "setup" not in r, r
    assert r["detect_ms"] is not None and r["stopping_ms"] is not None, r
    assert r["off_ms"] is not None and r["exit_ms"] is not None, r
    assert r["dsp_rc"] == 1 and r["named"] and not r["traceback"], r
    assert not r["left"] and _left() == [], r


@pytest.mark.slow
@pytest.mark.timeout(TIMEOUT_S)
def test_runs_in_a_row_on_one_dsp_never_track_a_setpoint_of_another_run(trust, tmp_path,
                                                                      capsys):
    """Three spm pc runs on one spm dsp, every tick observed: no RUNNING tick tracks a
    setpoint stamped before its run's ARM, the observer lost nothing."""
    trust.run_pc_runs(3, tmp_path)
    out = capsys.readouterr().out
    assert "setpoints tracked of another run (stamped before its ARM): 0;" in out, out
    assert "the observer lost 0 telemetry rows" in out, out
    assert _left() == []
