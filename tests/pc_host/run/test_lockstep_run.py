"""``spm sim``'s sequence in this process (pc_host.run.LockstepRun)."""

from __future__ import annotations

import pytest

import pc_host.host._host as host_module
import pc_host.run._lockstep as lockstep_run_module
from pc_host.feasibility import check_trajectory
from pc_host.run import LockstepRun
from pc_host.trajectory import load_trajectory
from shared.config import load_config
from shared.errors import ConfigError


def test_spm_sim_checks_the_trajectory_once_and_the_run_plan_once(tmp_path, monkeypatch):
    checked = []

    def counting(config, traj, *args, **kwargs):
        checked.append(traj.name)
        return check_trajectory(config, traj, *args, **kwargs)

    for module in (host_module, lockstep_run_module):       # wherever a check may be made
        monkeypatch.setattr(module, "check_trajectory", counting, raising=False)
    traj = load_trajectory("ptp:z=5mm,T=0.5")
    config = load_config(None, ["host.settle_s=0.1"])
    calls = []
    result = LockstepRun(config, traj, tmp_path / "sim",
                         progress=lambda done, total: calls.append((done, total))).run()
    assert result.exit_code == 0, result.outcome
    assert checked == [traj.name, "run"]
    assert len(calls) >= 2 and calls[-1][0] == calls[-1][1]     # ends at the whole run
    assert all(done <= total for done, total in calls)


def test_a_config_the_harness_refuses_leaves_no_run_folder(tmp_path):
    folder = tmp_path / "sim"
    beyond = round(load_config().supervisor.model_max_age_s * 1000) + 1   # ticks of 1 ms
    config = load_config(None, [f"lockstep.model_delay_ticks={beyond}"])
    with pytest.raises(ConfigError) as info:
        LockstepRun(config, load_trajectory("ptp:z=5mm,T=0.5"), folder).run()
    assert f"lockstep.model_delay_ticks: found {beyond}" in str(info.value)
    assert not folder.exists()
