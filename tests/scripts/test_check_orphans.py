"""scripts/check_orphans.py in short: ``spm run`` killed (SIGKILL) at a few moments of its
DSP's start-up, and after it; every process of its tree ends and nothing is left in /dev/shm
(the outcome only: the 2 s target is the script's figure, on a machine that is not loaded)."""

from __future__ import annotations

import os

import pytest

from shared.config import load_config
from tests.scripts.conftest import script_module

# A DSP told of its launcher's death stops at once; one that misses it stops as an orphan
# (the PC's heartbeat timeout, then [supervisor] orphan_timeout_s): the bound is that path's,
# with the loaded machine's margin.
_CFG = load_config()
_BOUND_S = 10 * (_CFG.dpram.heartbeat_timeout_s + _CFG.supervisor.orphan_timeout_s)


@pytest.fixture(scope="module")
def orphans(repo_root):
    with script_module(repo_root / "scripts" / "check_orphans.py") as module:
        yield module


@pytest.mark.slow
@pytest.mark.timeout(300)           # the launcher's imports and the DSP's start, loaded machine
@pytest.mark.parametrize("delay_s", [0.0, 1.5])     # as its first child starts; while it loads
def test_a_launcher_killed_during_the_dsps_start_up_leaves_nothing(orphans, tmp_path, delay_s):
    trial = orphans.kill_once(delay_s, tmp_path / "run", f"t-orph-{os.getpid()}",
                              child_first=True)
    assert trial.tree, "no process was started before the kill"
    assert trial.survivors == [], f"left running after the launcher's death: {trial}"
    assert trial.gone_s < _BOUND_S, trial
    assert trial.shm_left == [], trial
