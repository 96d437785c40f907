"""What the report recomputes offline from a run's telemetry: poses and the nominal models,
chunk by chunk along the run.

- the commanded pose: forward kinematics of the setpoint's l_d (the PC made l_d by inverse
  kinematics of the plan's pose; the round trip is exact to ~1e-11 m);
- the encoder pose and the model (M, V, G) at each tick's feedback (l_m, l_dot): one
  ``shared.dynamics.PcCycle`` step per tick, warm-started along the run as the PC's is;
- the model the DSP used at tick t: the one computed from the feedback of tick
  ``status.model_tick`` (the same PcCycle step, found by its row), and its feed-forward
  M l_dd_d + V + G with the tick's desired acceleration.

Rows whose model is the DSP's start model (``model_tick`` -1) or whose model tick is not in
the log have no "model used" (NaN, ``model_row`` -1); a failed FK gives NaN poses.

``OfflineStream`` computes these a chunk of rows at a time, in row order (the solvers carry
their warm start from chunk to chunk, so any split gives the same numbers bit for bit): it
keeps the models of the last ``lookback`` rows, the farthest back any row's model is, and
nothing else of the rows before. ``recompute`` is the same over a whole (short) run.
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
    """Per-row arrays of a run's rows (or of one chunk of them). Poses (n, 6) in m and rad;
    models M (n, 6, 6) kg, V and G (n, 6) N at each row's own feedback; ``model_row`` (n,)
    the row (of the run) whose feedback made the model used (-1: none known);
    ``feedforward_n`` (n, 6) the model used times the row's l_dd_d plus its V + G;
    ``total_now_n`` the same with the row's own model (what the model used would have been
    with no delay); ``used_m_kg``, ``used_v_n``, ``used_g_n``: the model used, at the rows
    with ``model_row`` >= 0 (in their order)."""

    pose_cmd: np.ndarray
    pose_enc: np.ndarray
    m_kg: np.ndarray
    v_n: np.ndarray
    g_n: np.ndarray
    model_row: np.ndarray
    feedforward_n: np.ndarray
    total_now_n: np.ndarray
    used_m_kg: np.ndarray
    used_v_n: np.ndarray
    used_g_n: np.ndarray


def model_rows(ticks: np.ndarray, model_tick: np.ndarray) -> np.ndarray:
    """The row of each ``model_tick`` among ``ticks`` (increasing), -1 where it is absent
    (the start model's -1, or a tick before the log began or lost from it)."""
    if len(ticks) == 0:
        return np.full(np.shape(model_tick), -1)
    pos = np.clip(np.searchsorted(ticks, model_tick), 0, len(ticks) - 1)
    return np.where((model_tick >= 0) & (ticks[pos] == model_tick), pos, -1)


class OfflineStream:
    """``chunk(a, rows)``: the Offline of telemetry rows a .. a + len(rows), called for
    consecutive chunks from row 0. ``ticks``: the run's feedback ticks (n,) (to find each
    model's row); ``lookback``: at least the largest row - model_row of the run."""

    def __init__(self, config: Config, ticks: np.ndarray, lookback: int):
        ref = np.asarray(config.hal.homing.reference_pose, float)
        self._fk = ForwardKinematics(config.geometry, config.kinematics, ref)
        self._pc = PcCycle(config.machine, config.kinematics, ref)
        self._ticks, self._lookback = ticks, max(0, int(lookback))
        self._next = 0
        # The models of the rows kept from earlier chunks: rows (c,), M, V, G.
        self._rows = np.zeros(0, np.int64)
        self._m, self._v, self._g = np.zeros((0, 6, 6)), np.zeros((0, 6)), np.zeros((0, 6))
        self._rec = np.zeros(1, DYNAMICS)

    def _poses_and_models(self, rows: np.ndarray):
        fb, n = rows["feedback"], len(rows)
        l_d = np.ascontiguousarray(rows["setpoint"]["l_d_m"], dtype=float)
        l_m = np.ascontiguousarray(fb["l_m"], dtype=float)
        l_dot = np.ascontiguousarray(fb["l_dot_mps"], dtype=float)
        cmd = np.full((n, 6), np.nan)
        for i in range(n):
            if self._fk.solve_into(l_d[i]) == FkStatus.CONVERGED:
                cmd[i] = self._fk.pose
        if len(self._rec) < n:
            self._rec = np.zeros(n, DYNAMICS)
        rec, ticks = self._rec[:n], fb["tick"]
        for i in range(n):
            self._pc.step_into(l_m[i], l_dot[i], rec[i, ...], int(ticks[i]))
        bad = rec["valid"] == 0
        out = []
        for key in ("pose_m_rad", "m_kg", "v_n", "g_n"):
            x = np.array(rec[key], dtype=float)
            x[bad] = np.nan
            out.append(x)
        return cmd, *out

    def chunk(self, a: int, rows: np.ndarray) -> Offline:
        if a != self._next:
            raise ValueError(f"OfflineStream: found a chunk at row {a}, expected {self._next}")
        b = a + len(rows)
        self._next = b
        cmd, pose, m, v, g = self._poses_and_models(rows)
        model_row = model_rows(self._ticks, np.asarray(rows["status"]["model_tick"]))
        used = model_row >= 0
        k = model_row[used]
        # The model used: of this chunk's rows, or of those kept from before.
        here = k >= a
        at = np.searchsorted(self._rows, k[~here])
        if np.any(at >= len(self._rows)) or np.any(self._rows[np.minimum(
                at, max(len(self._rows) - 1, 0))] != k[~here]):
            raise ValueError(f"OfflineStream: rows {a}..{b - 1} use models from more than "
                             f"the lookback of {self._lookback} rows before them")
        um, uv, ug = (np.empty((len(k),) + x.shape[1:]) for x in (m, v, g))
        for used_x, x, kept in ((um, m, self._m), (uv, v, self._v), (ug, g, self._g)):
            used_x[here] = x[k[here] - a]
            used_x[~here] = kept[at]
        l_dd = np.asarray(rows["setpoint"]["l_dd_d_mps2"], dtype=float)
        ff = np.full((len(rows), 6), np.nan)
        ff[used] = np.einsum("nij,nj->ni", um, l_dd[used]) + uv + ug
        total = np.einsum("nij,nj->ni", m, l_dd) + v + g
        keep = self._rows >= b - self._lookback
        first = max(a, b - self._lookback) - a
        self._rows = np.concatenate([self._rows[keep], np.arange(a + first, b)])
        self._m = np.concatenate([self._m[keep], m[first:]])
        self._v = np.concatenate([self._v[keep], v[first:]])
        self._g = np.concatenate([self._g[keep], g[first:]])
        return Offline(pose_cmd=cmd, pose_enc=pose, m_kg=m, v_n=v, g_n=g, model_row=model_row,
                       feedforward_n=ff, total_now_n=total, used_m_kg=um, used_v_n=uv,
                       used_g_n=ug)


def lookback_of(ticks: np.ndarray, model_tick: np.ndarray) -> int:
    """The largest row - model_row of rows with a known model (0 if none)."""
    rows = model_rows(ticks, model_tick)
    used = rows >= 0
    return int((np.flatnonzero(used) - rows[used]).max()) if used.any() else 0


def recompute(config: Config, telemetry: np.ndarray) -> Offline:
    """The offline arrays of ``telemetry`` (n,) TELEMETRY rows in tick order, whole (for a
    short run, or a test: the report itself goes chunk by chunk)."""
    ticks = np.asarray(telemetry["feedback"]["tick"])
    model_tick = np.asarray(telemetry["status"]["model_tick"])
    stream = OfflineStream(config, ticks, lookback_of(ticks, model_tick))
    return stream.chunk(0, np.asarray(telemetry))
