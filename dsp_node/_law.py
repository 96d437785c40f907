"""The joint-axis sliding-mode law of eq. (9), behind a small Controller interface.

    u_j = m_jj [l_dd_d,j - lambda e_dot_j - k sat(s_j, s_o)] + n_j + V_j + G_j
    s_j = e_dot_j + lambda e_j,  e_j = l_j - l_d,j,  n_j = sum over k != j of m_jk l_dd_d,k

The coupling term leaves the diagonal out, so that m_jj l_dd_d,j is counted once (the paper
prints the sum over every k: ARCHITECTURE.md, "The control law, read carefully"). M, V, G
are the PC's latest nominal model (or the start model at the homing pose). The request is
kept beside the limited force: a law that clips first never sees the board's SATURATED bit.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from dsp_node._kernels import sliding_mode
from shared.records import N_LEGS


@dataclass(frozen=True)
class SlidingModeGains:
    """lambda (rad/s), s_o (m/s), k (N/kg = m/s^2), the same for every leg."""

    lambda_rad_s: float
    s_o_mps: float
    k_n_per_kg: float

    @classmethod
    def of(cls, control) -> SlidingModeGains:
        """From a ``[control]`` section (shared.config.ControlConfig)."""
        return cls(control.lambda_rad_s, control.s_o_mps, control.k_n_per_kg)


class Controller(Protocol):
    """What the servo needs of a law: its gains, and one step into its own arrays.

    ``step`` reads l, l_dot, the setpoint (l_d, l_dot_d, l_dd_d) and the model (M, V, G),
    all (6,) or (6, 6) float arrays, and fills ``u_request_n``, ``u_n`` (after the limit),
    ``e_m``, ``s_mps`` (each (6,), the controller's own); returns True if it limited a force.
    """

    gains: object
    u_request_n: np.ndarray
    u_n: np.ndarray
    e_m: np.ndarray
    s_mps: np.ndarray

    def step(self, l_m, l_dot_mps, l_d_m, l_dot_d_mps, l_dd_d_mps2, m_kg, v_n, g_n) -> bool: ...


class SlidingModeLaw:
    """Eq. (9) on preallocated arrays; ``force_limit_n`` is the amplifiers' peak force."""

    def __init__(self, gains: SlidingModeGains, force_limit_n: float):
        self.gains = gains
        self.force_limit_n = float(force_limit_n)
        self._lam, self._inv_so, self._k = (float(gains.lambda_rad_s), 1.0 / gains.s_o_mps,
                                            float(gains.k_n_per_kg))
        # One block (6, 6), its rows the outputs: the servo's fused tick fills it in one call.
        self.out = np.zeros((6, N_LEGS))
        (self.u_request_n, self.u_n, self.e_m, self.e_dot_mps, self.s_mps,
         self.n_n) = self.out

    def step(self, l_m, l_dot_mps, l_d_m, l_dot_d_mps, l_dd_d_mps2, m_kg, v_n, g_n) -> bool:
        """Eq. (9) into ``u_request_n``, ``u_n``, ``e_m``, ``e_dot_mps``, ``s_mps``, ``n_n``;
        True if a force was limited (C-contiguous float64 arrays; compiled, _kernels)."""
        return sliding_mode(l_m, l_dot_mps, l_d_m, l_dot_d_mps, l_dd_d_mps2, m_kg, v_n, g_n,
                            self._lam, self._inv_so, self._k, self.force_limit_n, self.e_m,
                            self.e_dot_mps, self.s_mps, self.n_n, self.u_request_n, self.u_n)
