"""The servo tick's arithmetic as compiled kernels: numpy's per-call overhead (about 0.5 us a
ufunc on these machines, 40 of them a tick) is most of a tick in plain numpy, and numba takes
it to about a microsecond a call. Arrays (6,) and (6, 6) float64, the caller's, written in
place; nothing allocates. The formulas are documented where they are used (_estimator,
_law); each loop here is over the six legs.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from shared import numba_cache

numba_cache.install()  # before the first @njit (see shared.numba_cache)


@njit(cache=True, nogil=True)
def observer_update(x, v, length, acc, has_acc, dt, alpha, beta):   # pragma: no cover
    """Predict with the acceleration fed forward (if ``has_acc``), correct with the residual."""
    for j in range(6):
        a = acc[j] if has_acc else 0.0
        xp = x[j] + v[j] * dt + 0.5 * a * dt * dt
        vp = v[j] + a * dt
        r = length[j] - xp
        x[j] = xp + alpha * r
        v[j] = vp + beta / dt * r


@njit(cache=True, nogil=True)
def sliding_mode(l, l_dot, l_d, l_dot_d, l_dd_d, m, vv, g, lam, inv_so, k, limit,
                 e, e_dot, s, n, u_request, u):                        # pragma: no cover
    """Eq. (9) with n_j over k != j; returns True if a force was limited."""
    limited = False
    for j in range(6):
        ej = l[j] - l_d[j]
        edj = l_dot[j] - l_dot_d[j]
        sj = edj + lam * ej
        sat = sj * inv_so
        if sat > 1.0:
            sat = 1.0
        elif sat < -1.0:
            sat = -1.0
        nj = 0.0
        for c in range(6):
            if c != j:
                nj += m[j, c] * l_dd_d[c]
        uj = m[j, j] * (l_dd_d[j] - lam * edj - k * sat) + nj + vv[j] + g[j]
        e[j], e_dot[j], s[j], n[j], u_request[j] = ej, edj, sj, nj, uj
        if uj > limit:
            u[j] = limit
            limited = True
        elif uj < -limit:
            u[j] = -limit
            limited = True
        else:
            u[j] = uj            # NaN stays NaN (compares False): the board sends 0
    return limited


@njit(cache=True, nogil=True)
def outside_or_rate(l, l_dot, l_d, check_target, lo, hi, clip_out):    # pragma: no cover
    """(any leg or target outside [lo, hi], max |l_dot|); ``clip_out`` gets l clipped."""
    outside = False
    rate = 0.0
    for j in range(6):
        lj = l[j]
        if not (lo <= lj <= hi):
            outside = True
        if check_target and not (lo <= l_d[j] <= hi):
            outside = True
        clip_out[j] = min(max(lj, lo), hi)
        r = abs(l_dot[j])
        if r > rate or r != r:
            rate = r
    return outside, rate


def warm() -> None:
    """Run each kernel once (a fresh process compiles or loads them here, not in a tick)."""
    z, m = np.zeros(6), np.eye(6)
    observer_update(z.copy(), z.copy(), z, z, True, 1e-3, 0.5, 0.1)
    sliding_mode(z, z, z, z, z, m, z, z, 1.0, 1.0, 1.0, 1.0, *(np.zeros(6) for _ in range(6)))
    outside_or_rate(z, z, z, True, 0.0, 1.0, np.zeros(6))
