"""The model object: batches equal single calls, the allocation-free paths, bad input."""

from __future__ import annotations

import numpy as np
import pytest

from shared.dynamics import DynamicsModel
from tests.shared.dynamics.dyn_cases import random_states


def test_batches_equal_single_calls(machine):
    model = DynamicsModel(machine)
    poses, rates, accs = random_states(machine, 30, seed=13)
    u = model.forces(poses, rates, accs)
    m, v, g = model.mvg_batch(poses, rates)
    for k in range(len(poses)):
        assert np.array_equal(u[k], model.forces(poses[k], rates[k], accs[k]))
        mk, vk, gk = model.mvg(poses[k], rates[k])
        assert np.array_equal(m[k], mk) and np.array_equal(v[k], vk)
        assert np.array_equal(g[k], gk)


def test_into_variants_write_the_callers_arrays(default_machine):
    model = DynamicsModel(default_machine)
    pose, rate, acc = (np.ascontiguousarray(x[0]) for x in random_states(default_machine, 1, 3))
    m, v, g, u = np.empty((6, 6)), np.empty(6), np.empty(6), np.empty(6)
    assert model.mvg_into(pose, rate, m, v, g) is True
    assert model.forces_into(pose, rate, acc, u) is True
    mm, vv, gg = model.mvg(pose, rate)
    assert np.array_equal(m, mm) and np.array_equal(v, vv) and np.array_equal(g, gg)
    assert np.array_equal(u, model.forces(pose, rate, acc))


def test_a_pose_without_a_jacobian_gives_nan_and_false(default_machine):
    model = DynamicsModel(default_machine)
    bad = np.full(6, np.nan)
    m, v, g, u = np.zeros((6, 6)), np.zeros(6), np.zeros(6), np.zeros(6)
    assert model.mvg_into(bad, np.zeros(6), m, v, g) is False
    assert np.isnan(m).all() and np.isnan(v).all() and np.isnan(g).all()
    assert model.forces_into(bad, np.zeros(6), np.zeros(6), u) is False
    assert np.isnan(u).all()
    # The next good state is unaffected by the bad one.
    assert np.isfinite(model.mvg(np.zeros(6), np.zeros(6))[0]).all()


@pytest.mark.parametrize("args", [(np.zeros(5), np.zeros(6)), (np.zeros(6), np.zeros((2, 3)))])
def test_wrong_shapes_are_refused(default_machine, args):
    with pytest.raises(ValueError, match="expected"):
        DynamicsModel(default_machine).mvg(*args)
