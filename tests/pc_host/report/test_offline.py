"""The offline recomputation: commanded and encoder poses, the model used, its feed-forward."""

from __future__ import annotations

import numpy as np

from pc_host.report import recompute
from pc_host.report._offline import model_rows
from shared.dynamics import DynamicsModel
from tests.pc_host.report.synthetic import pose_path, synthetic_run


def test_poses_and_the_model_used_with_its_feed_forward(config):
    age = 3
    run = synthetic_run(config, age_ticks=age, n=300)
    off = recompute(config, run.telemetry)
    pose, rate, _ = pose_path(300)
    # FK of the IK of a pose: the round trip is exact to the solver's 1e-10 m tolerance.
    np.testing.assert_allclose(off.pose_cmd, pose, atol=1e-8)
    np.testing.assert_allclose(off.pose_enc, pose, atol=1e-8)
    assert list(off.model_row[:age]) == [-1] * age           # the start model: none known
    np.testing.assert_array_equal(off.model_row[age:], np.arange(300 - age))
    l_dd = run.telemetry["setpoint"]["l_dd_d_mps2"]
    model = DynamicsModel(config.machine)
    for t in (age, 150, 299):
        m, v, g = model.mvg(pose[t - age], rate[t - age])
        np.testing.assert_allclose(off.feedforward_n[t], m @ l_dd[t] + v + g, rtol=1e-7)
        m, v, g = model.mvg(pose[t], rate[t])
        np.testing.assert_allclose(off.total_now_n[t], m @ l_dd[t] + v + g, rtol=1e-7)
    assert np.isnan(off.feedforward_n[:age]).all()


def test_model_rows_finds_ticks_and_says_when_absent():
    ticks = np.array([5, 6, 7, 9, 10])                     # tick 8 lost
    np.testing.assert_array_equal(model_rows(ticks, np.array([-1, 4, 5, 7, 8, 10, 11])),
                                  [-1, -1, 0, 2, -1, 4, -1])
    np.testing.assert_array_equal(model_rows(np.zeros(0, int), np.array([0, 1])), [-1, -1])
