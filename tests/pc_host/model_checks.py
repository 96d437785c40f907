"""The check both the PC's tests and the lock-step tests make of a DYNAMICS record."""

from __future__ import annotations

import numpy as np


def assert_model_of_feedback(kin, model, m, fb) -> None:
    """``m`` (a DYNAMICS record) is the nominal model at the FK pose of ``fb`` (a feedback
    record with ``l_m``, ``l_dot_mps``): its pose gives fb's legs, its rate fb's leg rates
    through the Jacobian, and M, V, G are ``model.mvg`` there."""
    pose = m["pose_m_rad"]
    assert np.abs(kin.leg_lengths(pose) - fb["l_m"]).max() < 1e-9
    assert np.allclose(kin.jacobian(pose) @ m["pose_rate"], fb["l_dot_mps"], atol=1e-9)
    M, V, G = model.mvg(pose, m["pose_rate"])
    assert np.allclose(m["m_kg"], M, rtol=1e-9, atol=1e-9)
    assert np.allclose(m["v_n"], V, rtol=1e-9, atol=1e-7)
    assert np.allclose(m["g_n"], G, rtol=1e-9, atol=1e-7)
