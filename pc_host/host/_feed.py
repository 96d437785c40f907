"""Tick-indexed setpoints from the run plan, and the shell that keeps the FIFO ahead.

Setpoint ``k`` of a run is for DSP tick ``tick0 + k`` at plan time ``k * period``: l_d,
l_dot_d and l_dd_d by inverse kinematics with the Jacobians (``Kinematics.leg_motion``),
computed a chunk at a time (one compiled batch call per chunk, not one per tick).
"""

from __future__ import annotations

import numpy as np

from pc_host.host._plan import RunPlan
from shared.clock import seconds_to_ticks
from shared.dpram import Status
from shared.kinematics import Kinematics
from shared.records import SETPOINT

CHUNK = 128     # setpoints computed per batch
END_TICKS = 25  # a plan without a final hold is done this many ticks before its last one


def setpoints(plan: RunPlan, kin: Kinematics, period_ns: int, tick0: int, first: int,
              count: int) -> np.ndarray:
    """Setpoints ``first .. first + count - 1`` of ``plan`` as a (count,) SETPOINT array
    (ticks ``tick0 + k``; plan time ``k * period_ns``)."""
    k = np.arange(first, first + count)
    s = plan.sample(k * (period_ns * 1e-9))
    out = np.zeros(count, SETPOINT)
    out["tick"] = tick0 + k
    out["l_d_m"], out["l_dot_d_mps"], out["l_dd_d_mps2"] = kin.leg_motion(
        s.pose, s.pose_rate, s.pose_acc)
    return out


def plan_ticks(plan: RunPlan, period_ns: int) -> int:
    """Setpoints in the plan: every tick from its start up to and including its end."""
    return int(np.floor(plan.duration_s / (period_ns * 1e-9) + 1e-9)) + 1


class Feeder:
    """Keeps the setpoint FIFO ``lookahead`` ticks ahead of the DSP's latest tick.

    ``top_up(dsp_tick)`` pushes the plan's next setpoints while their tick is at most
    ``dsp_tick + lookahead`` and the FIFO takes them; returns how many it pushed. ``done``
    when every setpoint is in the FIFO; ``last_tick`` is the plan's final tick.
    """

    def __init__(self, fifo, plan: RunPlan, kin: Kinematics, period_ns: int, tick0: int,
                 lookahead: int):
        self.fifo, self.plan, self.kin = fifo, plan, kin
        self.period_ns, self.tick0, self.lookahead = period_ns, tick0, lookahead
        self.total = plan_ticks(plan, period_ns)
        self.last_tick = tick0 + self.total - 1
        self.pushed = 0
        self._chunk = np.zeros(0, SETPOINT)
        self._chunk_first = 0
        self._entry_rec = np.zeros((), SETPOINT)

    @property
    def done(self) -> bool:
        return self.pushed >= self.total

    @property
    def end_tick(self) -> int:
        """The DSP tick from which the run is done (its STOP sent): inside the plan's final
        hold at rest, the look-ahead before its last tick or the hold's first, whichever is
        later. From there the FIFO holds the rest of the hold - up to the look-ahead, what
        the PC is sized to lose its CPU for - so a STOP that comes late still finds
        setpoints, never a FIFO run dry (FIFO_UNDERFLOW, HOLD: at the end of 3 of 16
        repetitions of two soaks at load 3-6 when the margin was END_TICKS). A plan that
        ends without a hold: END_TICKS before its end (at most half the look-ahead)."""
        hold = self.plan.final_hold_s()
        if hold is None:
            return self.last_tick - min(self.lookahead // 2, END_TICKS)
        first = self.tick0 + seconds_to_ticks(hold, self.period_ns)
        return min(self.last_tick, max(first, self.last_tick - self.lookahead + 1))

    def _entry(self, k: int) -> np.ndarray:
        i = k - self._chunk_first
        if not 0 <= i < self._chunk.size:
            n = min(CHUNK, self.total - k)
            self._chunk = setpoints(self.plan, self.kin, self.period_ns, self.tick0, k, n)
            self._chunk_first, i = k, 0
        self._entry_rec[...] = self._chunk[i]   # one record passed always: the FIFO's cached view
        return self._entry_rec

    def top_up(self, dsp_tick: int) -> int:
        n = 0
        limit = dsp_tick + self.lookahead
        while not self.done and self.tick0 + self.pushed <= limit:
            if self.fifo.push(self._entry(self.pushed)) != Status.OK:
                break           # full (the FIFO counts it): retried at the next top-up
            self.pushed += 1
            n += 1
        return n
