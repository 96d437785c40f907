"""Eq. (9) against hand-computed cases: the coupling term over k != j, sat() on both sides of
the boundary layer, the force limit with the request kept."""

from __future__ import annotations

import numpy as np
import pytest

from dsp_node import SlidingModeGains, SlidingModeLaw

GAINS = SlidingModeGains(lambda_rad_s=60.0, s_o_mps=0.05, k_n_per_kg=1.5)


def _model():
    m = np.full((6, 6), 0.5)
    np.fill_diagonal(m, [10.0, 11.0, 12.0, 13.0, 14.0, 15.0])
    return m, np.arange(6) * 1.0, np.full(6, 100.0)


def test_law_matches_a_hand_computed_case():
    m, v, g = _model()
    law = SlidingModeLaw(GAINS, 720.0)
    l = np.full(6, 0.600)
    l_dot = np.zeros(6)
    l_d = np.array([0.600, 0.6001, 0.599, 0.600, 0.600, 0.600])
    l_dot_d = np.array([0.0, 0.0, 0.0, 0.001, -0.01, 0.0])
    l_dd_d = np.array([1.0, 0.0, 0.0, 0.0, 0.0, 2.0])
    limited = law.step(l, l_dot, l_d, l_dot_d, l_dd_d, m, v, g)
    # Leg 1: e 0, e_dot 0, s 0 -> sat 0; n = 0.5*(0+0+0+0+2) = 1.0
    #   u = 10*(1 - 0 - 0) + 1.0 + 0 + 100 = 111
    # Leg 2: e -1e-4, s = -6e-3 -> sat -0.12; n = 0.5*(1+2) = 1.5
    #   u = 11*(0 - 0 + 1.5*0.12) + 1.5 + 1 + 100 = 104.48
    # Leg 3: e +1e-3, s = 0.06 -> sat +1; u = 12*(-1.5) + 1.5 + 2 + 100 = 85.5
    # Leg 4: e_dot -1e-3, s = -1e-3 -> sat -0.02; u = 13*(0.06 + 0.03) + 1.5 + 3 + 100 = 105.67
    # Leg 5: e_dot 0.01, s = 0.01 -> sat 0.2; u = 14*(-0.6 - 0.3) + 1.5 + 4 + 100 = 92.9
    # Leg 6: l_dd_d 2; n = 0.5*1 = 0.5; u = 15*2 + 0.5 + 5 + 100 = 135.5
    expected = [111.0, 104.48, 85.5, 105.67, 92.9, 135.5]
    assert law.u_request_n == pytest.approx(expected, abs=1e-9)
    assert law.u_n == pytest.approx(expected, abs=1e-9)
    assert law.s_mps == pytest.approx([0, -6e-3, 0.06, -1e-3, 0.01, 0], abs=1e-12)
    assert not limited


def test_diagonal_is_counted_once():
    """With a pure l_dd_d on one leg and no error, u_j = m_jj l_dd_d,j + V + G (the printed
    sum over every k would give 2 m_jj l_dd_d,j)."""
    m, v, g = _model()
    law = SlidingModeLaw(GAINS, 720.0)
    l_dd_d = np.array([0, 0, 3.0, 0, 0, 0])
    law.step(np.full(6, 0.6), np.zeros(6), np.full(6, 0.6), np.zeros(6), l_dd_d, m, v, g)
    assert law.u_request_n[2] == pytest.approx(12.0 * 3.0 + 2.0 + 100.0, abs=1e-12)
    assert law.u_request_n[0] == pytest.approx(0.5 * 3.0 + 0.0 + 100.0, abs=1e-12)


def test_force_limit_keeps_the_request():
    m, v, g = _model()
    law = SlidingModeLaw(GAINS, 720.0)
    g = np.array([800.0, -900.0, 0, 0, 0, 0])
    limited = law.step(np.full(6, 0.6), np.zeros(6), np.full(6, 0.6), np.zeros(6),
                       np.zeros(6), m, np.zeros(6), g)
    assert limited
    assert law.u_request_n[:2] == pytest.approx([800.0, -900.0])
    assert law.u_n[:2] == pytest.approx([720.0, -720.0])


def test_step_allocates_nothing():
    import tracemalloc

    m, v, g = _model()
    law = SlidingModeLaw(GAINS, 720.0)
    args = (np.full(6, 0.6), np.zeros(6), np.full(6, 0.601), np.zeros(6), np.ones(6), m, v, g)
    law.step(*args)
    tracemalloc.start()
    for _ in range(2000):      # numpy's own caches fill here (about 7 kB, once)
        law.step(*args)
    first, _ = tracemalloc.get_traced_memory()
    for _ in range(20000):
        law.step(*args)
    kept, _peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert kept - first < 512          # measured: 120 B over 20,000 steps
