"""What the report recomputes offline from a run's telemetry: poses and the nominal models.

- the commanded pose: forward kinematics of the setpoint's l_d (the PC made l_d by inverse
  kinematics of the plan's pose; the round trip is exact to ~1e-11 m);
- the encoder pose and the model (M, V, G) at each tick's feedback (l_m, l_dot): one
  ``shared.dynamics.PcCycle`` step per tick, warm-started along the run as the PC's is;
- the model the DSP used at tick t: the one computed from the feedback of tick
  ``status.model_tick`` (the same PcCycle step, found by its row), and its feed-forward
  M l_dd_d + V + G with the tick's desired acceleration.

Rows whose model is the DSP's start model (``model_tick`` -1) or whose model tick is not in
the log have no "model used" (NaN, ``model_row`` -1); a failed FK gives NaN poses.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from shared.config import Config
from shared.dynamics import PcCycle
from shared.kinematics import FkStatus, ForwardKinematics
from shared.records import DYNAMICS


@dataclass(frozen=True, eq=False)
class Offline:
    """Per-row arrays of a run (n rows of its telemetry). Poses (n, 6) in m and rad; models
    M (n, 6, 6) kg, V and G (n, 6) N at each row's own feedback; ``model_row`` (n,) the row
    whose feedback made the model used (-1: none known); ``feedforward_n`` (n, 6) the model
    used times the row's l_dd_d plus its V + G; ``total_now_n`` the same with the row's own
    model (what the model used would have been with no delay)."""

    pose_cmd: np.ndarray
    pose_enc: np.ndarray
    m_kg: np.ndarray
    v_n: np.ndarray
    g_n: np.ndarray
    model_row: np.ndarray
    feedforward_n: np.ndarray
    total_now_n: np.ndarray


def _commanded_poses(config: Config, l_d: np.ndarray) -> np.ndarray:
    fk = ForwardKinematics(config.geometry, config.kinematics,
                           np.asarray(config.hal.homing.reference_pose, float))
    out = np.full((len(l_d), 6), np.nan)
    for i in range(len(l_d)):
        if fk.solve_into(l_d[i]) == FkStatus.CONVERGED:
            out[i] = fk.pose
    return out


# Rows of DYNAMICS records computed at a time: the records (~0.5 kB a row) are a scratch
# copied into the result's arrays, never a whole run's worth.
_CHUNK_ROWS = 4096


def _models(config: Config, l_m: np.ndarray, l_dot: np.ndarray, ticks: np.ndarray):
    pc = PcCycle(config.machine, config.kinematics,
                 np.asarray(config.hal.homing.reference_pose, float))
    n = len(l_m)
    pose, v, g = (np.empty((n, 6)) for _ in range(3))
    m = np.empty((n, 6, 6))
    rec = np.zeros(min(n, _CHUNK_ROWS), DYNAMICS)
    for a in range(0, n, _CHUNK_ROWS):
        b = min(n, a + _CHUNK_ROWS)
        for i in range(a, b):
            pc.step_into(l_m[i], l_dot[i], rec[i - a, ...], int(ticks[i]))
        part, bad = rec[:b - a], rec["valid"][:b - a] == 0
        for out, key in ((pose, "pose_m_rad"), (m, "m_kg"), (v, "v_n"), (g, "g_n")):
            out[a:b] = part[key]
            out[a:b][bad] = np.nan
    return pose, m, v, g


def model_rows(ticks: np.ndarray, model_tick: np.ndarray) -> np.ndarray:
    """The row of each ``model_tick`` among ``ticks`` (increasing), -1 where it is absent
    (the start model's -1, or a tick before the log began or lost from it)."""
    if len(ticks) == 0:
        return np.full(np.shape(model_tick), -1)
    pos = np.clip(np.searchsorted(ticks, model_tick), 0, len(ticks) - 1)
    return np.where((model_tick >= 0) & (ticks[pos] == model_tick), pos, -1)


def recompute(config: Config, telemetry: np.ndarray) -> Offline:
    """The offline arrays of ``telemetry`` (n,) TELEMETRY rows in tick order."""
    fb, sp = telemetry["feedback"], telemetry["setpoint"]
    l_m = np.ascontiguousarray(fb["l_m"], dtype=float)
    l_dot = np.ascontiguousarray(fb["l_dot_mps"], dtype=float)
    l_d = np.ascontiguousarray(sp["l_d_m"], dtype=float)
    l_dd = np.asarray(sp["l_dd_d_mps2"], dtype=float)
    ticks = np.asarray(fb["tick"])
    pose_enc, m, v, g = _models(config, l_m, l_dot, ticks)
    rows = model_rows(ticks, np.asarray(telemetry["status"]["model_tick"]))
    used = rows >= 0
    ff = np.full((len(ticks), 6), np.nan)
    k = rows[used]
    ff[used] = np.einsum("nij,nj->ni", m[k], l_dd[used]) + v[k] + g[k]
    total = np.einsum("nij,nj->ni", m, l_dd) + v + g
    return Offline(pose_cmd=_commanded_poses(config, l_d), pose_enc=pose_enc, m_kg=m, v_n=v,
                   g_n=g, model_row=rows, feedforward_n=ff, total_now_n=total)
