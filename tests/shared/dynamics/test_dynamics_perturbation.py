"""The time-delay perturbation of Fig. 3: its definition, and its size along the paper's run."""

from __future__ import annotations

import numpy as np
import pytest

from shared.dynamics import DynamicsModel, delay_perturbation
from tests.shared.dynamics.dyn_cases import paper_states, random_states


def test_identical_values_give_zero(default_machine):
    model = DynamicsModel(default_machine)
    pose, rate, _ = (x[0] for x in random_states(default_machine, 1, seed=8))
    mvg = model.mvg(pose, rate)
    p = delay_perturbation(mvg, mvg)
    for field in ("m_pct", "m_leg_pct", "v_pct", "v_leg_pct", "g_pct", "g_leg_pct"):
        assert np.all(getattr(p, field) == 0.0)


def test_percentages_follow_the_definition():
    rng = np.random.default_rng(0)
    m_new = np.eye(6) * 50 + 0.0
    m_old = m_new.copy()
    m_old[2] *= 0.9  # row 3 off by 10 %
    v_new, g_new = rng.normal(size=6), np.full(6, 200.0)
    v_old, g_old = v_new.copy(), g_new.copy()
    v_old[4] += 0.5 * np.max(np.abs(v_new))
    g_old -= 2.0
    p = delay_perturbation((m_old, v_old, g_old), (m_new, v_new, g_new))
    assert np.isclose(p.m_pct, 100 * 5 / np.sqrt(6 * 50 ** 2))
    assert np.allclose(p.m_leg_pct, [0, 0, 10, 0, 0, 0])
    assert np.allclose(p.v_leg_pct, [0, 0, 0, 0, 50, 0])
    assert np.isclose(p.v_pct, 100 * 0.5 * np.max(np.abs(v_new)) / np.linalg.norm(v_new))
    assert np.isclose(p.g_pct, 1.0) and np.allclose(p.g_leg_pct, 1.0)


def test_zero_reference():
    zero = (np.eye(6), np.zeros(6), np.zeros(6))
    assert delay_perturbation(zero, zero).v_pct == 0.0
    p = delay_perturbation((np.eye(6), np.ones(6), np.zeros(6)), zero)
    assert np.isinf(p.v_pct) and np.isinf(p.v_leg_pct).all() and p.g_pct == 0.0


def test_batches_and_shape_checks():
    m, v, g = np.ones((4, 6, 6)), np.ones((4, 6)), np.ones((4, 6))
    p = delay_perturbation((m, v, g), (2 * m, 2 * v, 2 * g))
    assert p.m_pct.shape == (4,) and p.v_leg_pct.shape == (4, 6)
    assert np.allclose(p.m_pct, 50) and np.allclose(p.g_leg_pct, 50)
    with pytest.raises(ValueError, match="expected"):
        delay_perturbation((m, v, g), (m[0], v[0], g[0]))


def test_a_3_ms_old_model_is_close_along_the_paper_trajectory(default_machine):
    """The paper's Fig. 3 finds the delay's effect 'very small': M and G within 1 %
    (the PC took 2-3 ms); V changes faster (it follows the velocities) and is only reported."""
    model = DynamicsModel(default_machine)
    _, poses, rates, _ = paper_states(rate_hz=1000.0)
    m, v, g = model.mvg_batch(poses, rates)
    delay = 3
    p = delay_perturbation((m[:-delay], v[:-delay], g[:-delay]), (m[delay:], v[delay:], g[delay:]))
    assert 0.0 < np.max(p.m_pct) < 1.0
    assert 0.0 < np.max(p.g_pct) < 1.0
    # More delay, more perturbation (on average over the run).
    p6 = delay_perturbation((m[:-6], v[:-6], g[:-6]), (m[6:], v[6:], g[6:]))
    assert np.mean(p6.m_pct) > np.mean(p.m_pct) and np.mean(p6.v_pct) > np.mean(p.v_pct)
    print(f"3 ms: max M {np.max(p.m_pct):.3f} %, V {np.max(p.v_pct):.2f} % "
          f"(median {np.median(p.v_pct):.2f} %), G {np.max(p.g_pct):.4f} %")
