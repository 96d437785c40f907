"""The 1 ms path never compiles: after warm_up(), hot calls with any input add no numba
specialisation, and a wrong layout or dtype is a TypeError naming the argument."""

from __future__ import annotations

import numpy as np
import pytest
from numba.core import event

import shared.dynamics
import shared.kinematics
from shared.dynamics import DynamicsModel, PcCycle
from shared.kinematics import FkStatus, ForwardKinematics
from shared.numba_cache import compiled_signatures


@pytest.fixture(scope="module")
def warm():
    shared.kinematics.warm_up()
    shared.dynamics.warm_up()


def test_hot_calls_compile_nothing_even_with_a_non_contiguous_input(config, kin, warm):
    model = DynamicsModel(config.machine)
    fk = ForwardKinematics(config.geometry, config.kinematics)
    pose = np.array([0.01, -0.005, 0.02, 0.03, -0.02, 0.01])
    rate = np.array([0.05, 0.02, -0.01, 0.1, 0.05, -0.02])
    lengths = kin.leg_lengths(pose)
    strided = np.zeros((6, 2))
    strided[:, 0] = pose
    m, v, g, u = np.empty((6, 6)), np.empty(6), np.empty(6), np.empty(6)
    cycle, record = PcCycle(config.machine, config.kinematics), PcCycle.new_record()
    l_dot = kin.leg_motion(pose, rate, np.zeros(6))[1]
    before = compiled_signatures()
    with event.install_recorder("numba:compile") as recorder:
        for _ in range(3):
            assert fk.solve_into(lengths) == FkStatus.CONVERGED
            assert model.mvg_into(fk.pose, rate, m, v, g)
            assert model.forces_into(pose, rate, rate, u)
            assert cycle.step_into(lengths, l_dot, record, 1) == FkStatus.CONVERGED
        with pytest.raises(TypeError, match=r"mvg_into: pose: found a non-contiguous layout"):
            model.mvg_into(strided[:, 0], rate, m, v, g)
        with pytest.raises(TypeError, match=r"forces_into: pose_acc: found dtype float32"):
            model.forces_into(pose, rate, rate.astype(np.float32), u)
        with pytest.raises(TypeError, match=r"mvg_into: m_out: found shape \(36,\)"):
            model.mvg_into(pose, rate, np.empty(36), v, g)
        # The FK's hot path never raises: a strided or float32 input takes the slow path.
        fk.reset()
        strided[:, 1] = lengths
        assert fk.solve_into(strided[:, 1]) == FkStatus.CONVERGED
        assert fk.solve_into(lengths.astype(np.float32)) == FkStatus.CONVERGED
        assert fk.solve_into(lengths[:5]) == FkStatus.INVALID_INPUT
        kin.leg_lengths(strided.T)  # (2, 6) non-contiguous: converted by the Python face
        assert cycle.step_into(strided[:, 1], l_dot.astype(np.float32), record, 2) == 0
    assert recorder.buffer == []
    assert compiled_signatures() == before


def test_every_kernel_module_is_loaded_by_the_packages_and_counted(warm):
    counted = {name.rsplit(".", 1)[0] for name in compiled_signatures()}
    assert counted >= {"shared.kinematics.kernels", "shared.dynamics._kernels",
                       "shared.dynamics._assemble", "shared.dynamics._cycle_kernel"}


@pytest.mark.slow
@pytest.mark.timeout(900)   # the first start may compile what the suite has not (loaded: minutes)
def test_a_command_on_a_warm_checkout_compiles_nothing_and_says_nothing_of_it():
    """Every command's parser imports pc_host.soak, whose two histogram loops were compiled
    at each import (cache=False): every start said "compiling kernels (once per checkout)"
    and spent 0.3-1.5 s on it. The second of two starts finds everything in the cache."""
    from tests.processes import finished, spawn_cli

    for _ in range(2):
        p = spawn_cli("check", "ptp:z=5mm,T=1")
        code, _, err = finished(p, 600.0)
        assert code == 0, err
    assert "compiling kernels" not in err, err
