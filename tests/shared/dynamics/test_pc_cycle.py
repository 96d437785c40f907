"""The PC cycle as one compiled call: the record equals FK + X_dot + M, V, G done apart, and
every failure gives a NaN-free "not valid" record and keeps the warm start."""

from __future__ import annotations

import numpy as np
import pytest

from shared.config import load_config
from shared.dynamics import DynamicsModel, PcCycle
from shared.kinematics import FkStatus, Kinematics
from shared.records import DYNAMICS
from tests.shared.dynamics.dyn_cases import random_states

FLOAT_FIELDS = ("pose_m_rad", "pose_rate", "m_kg", "v_n", "g_n", "fk_residual_m")


@pytest.fixture(scope="module")
def settings():
    return load_config().kinematics


def test_the_record_equals_the_steps_done_apart(machine, settings):
    kin, model = Kinematics(machine.geometry), DynamicsModel(machine)
    cycle, out = PcCycle(machine, settings), PcCycle.new_record()
    poses, rates, _ = random_states(machine, 40, seed=21)
    for tick, (pose, rate) in enumerate(zip(poses, rates, strict=True)):
        l, l_dot, _ = kin.leg_motion(pose, rate, np.zeros(6))
        cycle.reset(pose + 1e-3)  # a warm start 1 mm / 1 mrad off
        assert cycle.step_into(l, l_dot, out, tick) == FkStatus.CONVERGED
        assert out["tick"] == tick and out["valid"] == 1 and out["fk_status"] == 0
        assert 1 <= out["fk_iterations"] <= 4 and out["compute_ns"] > 0
        assert out["fk_residual_m"] < settings.fk_tolerance_m
        # FK to 1e-10 m on the lengths: pose and rate are within 1.4e-11 / 2.7e-11 measured.
        np.testing.assert_allclose(out["pose_m_rad"], pose, rtol=0, atol=1e-10)
        np.testing.assert_allclose(out["pose_rate"], rate, rtol=0, atol=2e-10)
        # X_dot = J^-1 l_dot at the solved pose: 1.3e-15 from numpy's solve measured.
        np.testing.assert_allclose(out["pose_rate"], kin.pose_rate(out["pose_m_rad"], l_dot),
                                   rtol=0, atol=1e-13)
        # The leg state handed to the dynamics is the one mvg computes from the pose: M and G
        # come out bit for bit; V differs by rounding only (xi from J_t^-1 l_dot), 8e-16.
        m, v, g = model.mvg(out["pose_m_rad"], out["pose_rate"])
        assert np.array_equal(out["m_kg"], m) and np.array_equal(out["g_n"], g)
        np.testing.assert_allclose(out["v_n"], v, rtol=0, atol=1e-13 * np.abs(v).max())
        assert np.array_equal(cycle.last_pose, out["pose_m_rad"])


def _assert_not_valid(out, warm):
    assert out["valid"] == 0
    for name in FLOAT_FIELDS:
        assert not np.isnan(out[name]).any(), name
    assert np.array_equal(out["pose_m_rad"], warm)
    for name in ("pose_rate", "m_kg", "v_n", "g_n"):
        assert not out[name].any(), name


@pytest.mark.parametrize("case", ["outside the stroke", "nan length", "nan rate", "five lengths",
                                  "five rates", "not numbers"])
def test_a_failure_gives_a_nan_free_invalid_record_and_keeps_the_warm_start(
        default_machine, settings, case):
    kin = Kinematics(default_machine.geometry)
    cycle, out = PcCycle(default_machine, settings), PcCycle.new_record()
    pose = np.array([0.01, -0.01, 0.02, 0.02, -0.03, 0.01])
    rate = np.array([0.1, 0.0, -0.1, 0.2, 0.1, 0.0])
    l, l_dot, _ = kin.leg_motion(pose, rate, np.zeros(6))
    assert cycle.step_into(l, l_dot, out, 1) == FkStatus.CONVERGED
    warm = cycle.last_pose
    bad_l, bad_rate = l.copy(), l_dot.copy()
    if case == "outside the stroke":
        bad_l[2] = default_machine.geometry.leg_length_max_m + 0.01
    elif case == "nan length":
        bad_l[4] = np.nan
    elif case == "nan rate":
        bad_rate[0] = np.nan
    elif case == "five lengths":
        bad_l = bad_l[:5]
    elif case == "five rates":
        bad_rate = bad_rate[:5]
    else:
        bad_l = "six lengths"
    assert cycle.step_into(bad_l, bad_rate, out, 2) == FkStatus.INVALID_INPUT
    assert out["tick"] == 2 and out["fk_status"] == FkStatus.INVALID_INPUT
    _assert_not_valid(out, warm)
    assert np.array_equal(cycle.last_pose, warm)
    # The next good sample converges from the kept warm start.
    assert cycle.step_into(l, l_dot, out, 3) == FkStatus.CONVERGED and out["valid"] == 1


def test_a_diverging_solve_is_reported_with_a_finite_residual(default_machine, settings):
    kin = Kinematics(default_machine.geometry)
    cycle, out = PcCycle(default_machine, settings), PcCycle.new_record()
    l = kin.leg_lengths(np.array([0.0, 0.0, 0.05, 0.0, 0.0, 0.0]))
    cycle.reset(np.array([0.0, 0.0, 0.0, 1.4, 1.4, 0.0]))  # far off: Newton leaves the stroke
    status = cycle.step_into(l, np.zeros(6), out, 9)
    assert status in (FkStatus.DIVERGED, FkStatus.SINGULAR, FkStatus.ITERATION_LIMIT)
    _assert_not_valid(out, np.array([0.0, 0.0, 0.0, 1.4, 1.4, 0.0]))


def test_any_array_like_input_gives_the_same_record(default_machine, settings):
    kin = Kinematics(default_machine.geometry)
    pose = np.array([0.02, 0.01, -0.01, -0.02, 0.03, 0.05])
    l, l_dot, _ = kin.leg_motion(pose, np.full(6, 0.05), np.zeros(6))
    strided = np.zeros((2, 6, 2))
    strided[0, :, 1], strided[1, :, 1] = l, l_dot
    records = []
    for args in ((l, l_dot), (strided[0, :, 1], strided[1, :, 1]), (list(l), tuple(l_dot)),
                 (l.astype(np.float32).astype(float), l_dot)):
        cycle, out = PcCycle(default_machine, settings), PcCycle.new_record()
        assert cycle.step_into(*args, out, np.int64(4)) == FkStatus.CONVERGED
        records.append(out)
    for other in records[1:3]:
        for name in FLOAT_FIELDS:
            assert np.array_equal(other[name], records[0][name]), name


def test_a_row_of_an_array_of_records_is_written_in_place(default_machine, settings):
    kin = Kinematics(default_machine.geometry)
    cycle = PcCycle(default_machine, settings)
    trace = np.zeros(3, DYNAMICS)
    l = kin.leg_lengths(np.zeros(6))
    for tick in range(3):
        assert cycle.step_into(l, np.zeros(6), trace[tick, ...], 100 + tick) == 0
    assert trace["tick"].tolist() == [100, 101, 102] and trace["valid"].all()


@pytest.mark.parametrize("out", [np.zeros(1, DYNAMICS), np.zeros((), np.float64),
                                 np.zeros((), np.dtype([("tick", np.int64)])), None])
def test_a_wrong_record_is_a_type_error_naming_out(default_machine, settings, out):
    cycle = PcCycle(default_machine, settings)
    with pytest.raises(TypeError, match=r"PcCycle.step_into: out: found .* DYNAMICS"):
        cycle.step_into(np.full(6, 0.6), np.zeros(6), out, 0)


def test_a_bad_warm_start_is_refused(default_machine, settings):
    with pytest.raises(ValueError, match="PcCycle warm-start pose"):
        PcCycle(default_machine, settings, start_pose=np.array([0.0, np.nan, 0, 0, 0, 0]))
