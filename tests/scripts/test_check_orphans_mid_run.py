"""scripts/check_orphans.py's rig mid-run (the fault suite's PC killed under ``spm run`` and
DSP killed under it): SIGKILL while the DSP serves. The launcher's death ends its DSP (its
death signal) with nothing left; a killed DSP ends ``spm run`` with exit 1, its segment
reaped by the launcher. The outcome only (the times are the script's figures)."""

from __future__ import annotations

import os

import pytest

from shared.config import load_config
from tests.scripts.conftest import script_module

_CFG = load_config()
# The path a DSP takes if it misses its launcher's death: heartbeat, orphan timeout; loaded.
_BOUND_S = 10 * (_CFG.dpram.heartbeat_timeout_s + _CFG.supervisor.orphan_timeout_s)


def _serving_trial(orphans, tmp_path, name: str, target: str):
    """A trial whose DSP served at the kill: a run the loaded machine ended before it (a
    watchdog bite, a following error after a loss of both vCPUs) is tried again, twice."""
    for attempt in range(3):
        trial = orphans.kill_once(0.5, tmp_path / f"run{attempt}",
                                  f"t-orph-{name}-{os.getpid()}-{attempt}",
                                  after="running ptp", target=target)
        if trial.dsp_seen and trial.serving:
            break
    assert trial.ready and trial.dsp_seen and trial.serving, trial
    return trial


@pytest.fixture(scope="module")
def orphans(repo_root):
    with script_module(repo_root / "scripts" / "check_orphans.py") as module:
        yield module


@pytest.mark.slow
@pytest.mark.timeout(900)     # three trials at most
def test_spm_run_killed_mid_run_takes_its_dsp_with_it(orphans, tmp_path):
    trial = _serving_trial(orphans, tmp_path, "mid", "launcher")
    assert trial.exit_code == -9, trial
    assert trial.survivors == [] and trial.gone_s < _BOUND_S, trial
    assert trial.shm_left == [], trial


@pytest.mark.slow
@pytest.mark.timeout(900)     # three trials at most
def test_a_dsp_killed_under_spm_run_ends_it_with_exit_1_and_its_segment_reaped(orphans,
                                                                              tmp_path):
    trial = _serving_trial(orphans, tmp_path, "dsp", "dsp")
    assert trial.exit_code == 1, trial
    assert trial.survivors == [], trial
    assert trial.shm_left == [], trial
