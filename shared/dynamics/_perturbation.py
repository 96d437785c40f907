"""The "perturbation caused by time-delayed data" of the paper's Fig. 3, as percentages.

The DSP's law (9) uses the M, V, G the PC computed at an older state; this measures how far
those are from the values at the state now. With old = (M, V, G) at the older state and
new = (M, V, G) at the current one, and Delta = new - old:

    m_pct        = 100 ||Delta M||_F / ||M_new||_F
    m_leg_pct[j] = 100 ||Delta M[j, :]||_2 / ||M_new[j, :]||_2     (row j: m_jj and n_j's terms)
    v_pct        = 100 ||Delta V||_2 / ||V_new||_2
    v_leg_pct[j] = 100 |Delta V_j| / max_k |V_new,k|
    g_pct, g_leg_pct likewise for G.

Per-leg figures of V and G are scaled by the largest leg's value, not by their own: a leg
whose V_j passes through zero would otherwise show an unbounded percentage. A zero reference
gives 0 % when the difference is zero too and +inf otherwise. Inputs may carry leading batch
dimensions ((N,6,6), (N,6), (N,6)); the results then have them too.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class DelayPerturbation:
    """Percentage differences of M, V, G between an older and the current state (see module)."""

    m_pct: np.ndarray
    m_leg_pct: np.ndarray
    v_pct: np.ndarray
    v_leg_pct: np.ndarray
    g_pct: np.ndarray
    g_leg_pct: np.ndarray


def _percent(delta: np.ndarray, ref: np.ndarray) -> np.ndarray:
    delta, ref = np.broadcast_arrays(np.asarray(delta, float), np.asarray(ref, float))
    out = np.full(delta.shape, np.inf)
    ok = ref > 0.0
    out[ok] = 100.0 * delta[ok] / ref[ok]
    out[(ref == 0.0) & (delta == 0.0)] = 0.0
    return out


def delay_perturbation(old, new) -> DelayPerturbation:
    """Percentages of ``new - old`` for old = (M, V, G) then and new = (M, V, G) now."""
    m_old, v_old, g_old = (np.asarray(a, dtype=float) for a in old)
    m_new, v_new, g_new = (np.asarray(a, dtype=float) for a in new)
    if m_old.shape != m_new.shape or m_new.shape[-2:] != (6, 6):
        raise ValueError(f"M: found shapes {m_old.shape} and {m_new.shape}, expected equal "
                         "(..., 6, 6)")
    for name, a, b in (("V", v_old, v_new), ("G", g_old, g_new)):
        if a.shape != b.shape or b.shape != m_new.shape[:-1]:
            raise ValueError(f"{name}: found shapes {a.shape} and {b.shape}, expected "
                             f"{m_new.shape[:-1]}")
    dm = m_new - m_old
    v_pct, v_leg_pct = _vector_pct(v_new - v_old, v_new)
    g_pct, g_leg_pct = _vector_pct(g_new - g_old, g_new)
    return DelayPerturbation(
        m_pct=_percent(np.linalg.norm(dm, axis=(-2, -1)), np.linalg.norm(m_new, axis=(-2, -1))),
        m_leg_pct=_percent(np.linalg.norm(dm, axis=-1), np.linalg.norm(m_new, axis=-1)),
        v_pct=v_pct, v_leg_pct=v_leg_pct, g_pct=g_pct, g_leg_pct=g_leg_pct)


def _vector_pct(delta: np.ndarray, new: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    whole = _percent(np.linalg.norm(delta, axis=-1), np.linalg.norm(new, axis=-1))
    per_leg = _percent(np.abs(delta), np.max(np.abs(new), axis=-1, keepdims=True))
    return whole, per_leg
