"""What the DSP accepts of the PC's words: every value read from the segment range-checked.

A word of a working PC is always in range; one that is not comes from a corrupt segment (or a
PC of other sources) and is never used: the loop latches PEER_CORRUPT and stops in control
(``ServoLoop``). The checks here are pure: records and numbers in, a message or None out
(the message names the word, what was found and what was expected). The bounds are not the
motion's limits (the supervisor and ``spm check`` hold those); they say which values no
working PC writes:

- a setpoint: finite, every leg length within the geometry's stroke, rates within
  ``RATE_FACTOR`` x the actuator's rated speed, accelerations within ``ACCEL_MAX_MPS2``, its
  tick no further ahead than the FIFO holds;
- a dynamics record: ``valid`` 0 or 1; a valid one finite, for a tick already served, M's
  diagonal positive, every M entry within ``MODEL_FACTOR`` x the start model's largest, V and
  G within ``MODEL_FACTOR`` x the peak force.
"""

from __future__ import annotations

import numpy as np

from dsp_node import _kernels as K
from shared.records import N_LEGS, SETPOINT, record_words

RATE_FACTOR = 4.0           # x actuator.speed_max_mps: beyond any feasible plan's rate
ACCEL_MAX_MPS2 = 1000.0     # ~100 g at a leg: no plan of this machine comes near
MODEL_FACTOR = 100.0        # x the start model's largest |M| entry, x the peak force (V, G)


def _doubles(rec: np.ndarray, dtype: np.dtype, first: str, last: str) -> memoryview:
    """A memoryview ('d') of ``rec``'s float64 fields ``first``..``last`` (contiguous)."""
    lo = dtype.fields[first][1]
    hi = dtype.fields[last][1] + dtype.fields[last][0].itemsize
    return memoryview(rec.reshape(1).view(np.uint8))[lo:hi].cast("d")


class PeerLimits:
    """The bounds of the PC's values for ``config`` (``start_model``: the servo's M, V, G
    at the homing pose). ``setpoint_problem`` and ``dynamics_problem`` check the records
    ``sp`` and ``dyn`` given here (the loop's own, popped or read into): a compiled check
    a tick (``_kernels.setpoint_check``, ``dynamics_check``, ~1 us; the same checks in
    Python cost 5-7 us), the message worded only for a finding."""

    def __init__(self, config, m_start_kg: np.ndarray, sp: np.ndarray, dyn: np.ndarray):
        geo, act = config.geometry, config.actuator
        self.stroke_lo_m, self.stroke_hi_m = geo.leg_length_min_m, geo.leg_length_max_m
        self.rate_max_mps = RATE_FACTOR * act.speed_max_mps
        self.accel_max_mps2 = ACCEL_MAX_MPS2
        self.m_max_kg = MODEL_FACTOR * float(np.abs(m_start_kg).max())
        self.force_max_n = MODEL_FACTOR * act.force_peak_n
        self.start_tolerance_m = config.supervisor.start_tolerance_m
        self.start_speed_max_mps = config.supervisor.start_speed_mps
        self.fifo_capacity = config.dpram.fifo_capacity
        lim = np.zeros(K.L_N)
        lim[[K.L_LO, K.L_HI, K.L_RATE, K.L_ACCEL, K.L_M, K.L_FORCE]] = (
            self.stroke_lo_m, self.stroke_hi_m, self.rate_max_mps, self.accel_max_mps2,
            self.m_max_kg, self.force_max_n)
        self.bounds = lim               # the kernels' L_* vector
        self._sp, self._dyn = sp, dyn
        self._sp_words, self._dyn_words = record_words(sp), record_words(dyn)
        self._sp_all = _doubles(sp, SETPOINT, "l_d_m", "l_dd_d_mps2")
        n = N_LEGS
        self._sp_l, self._sp_v, self._sp_a = (self._sp_all[i * n:(i + 1) * n] for i in range(3))

    def setpoint_problem(self, tick: int) -> str | None:
        """What is wrong with the setpoint record for the tick ``tick`` (None: usable).
        Its own tick is checked by the caller (past: refused; this one far ahead: here)."""
        code = K.setpoint_check(self._sp_words, tick, self.fifo_capacity, self.bounds)
        return None if code == 0 else self.setpoint_message(code, tick)

    def setpoint_message(self, code: int, tick: int) -> str:
        """The words of the finding ``code`` (K.SP_*) of the setpoint record for ``tick``."""
        k = int(self._sp["tick"])
        if code == K.SP_AHEAD:
            return (f"setpoint tick {k}, expected at most {tick + self.fifo_capacity} (tick "
                    f"{tick} + the FIFO's capacity)")
        if code == K.SP_NOT_FINITE:
            return f"setpoint of tick {k}: a value not finite, {self._sp_all.tolist()}"
        if code == K.SP_STROKE:
            return (f"setpoint of tick {k}: l_d_m {[round(x, 6) for x in self._sp_l]}, "
                    f"expected within the stroke {self.stroke_lo_m:g}..{self.stroke_hi_m:g} m")
        name, values, bound, unit = (
            ("l_dot_d_mps", self._sp_v, self.rate_max_mps, "m/s") if code == K.SP_RATE else
            ("l_dd_d_mps2", self._sp_a, self.accel_max_mps2, "m/s^2"))
        return (f"setpoint of tick {k}: {name} {[round(x, 6) for x in values]}, "
                f"expected within +-{bound:g} {unit}")

    def dynamics_problem(self, tick: int) -> str | None:
        """What is wrong with the dynamics record read at tick ``tick`` (None: usable; an
        invalid one, ``valid`` 0, is usable: the servo ignores it)."""
        code = K.dynamics_check(self._dyn_words, tick, self.bounds)
        return None if code == 0 else self._dynamics_message(code, tick)

    def _dynamics_message(self, code: int, tick: int) -> str:
        dyn = self._dyn
        k = int(dyn["tick"])
        if code == K.DYN_VALID:
            return f"dynamics valid {int(dyn['valid'])}, expected 0 or 1"
        if code == K.DYN_TICK:
            return f"dynamics tick {k}, expected -1..{tick} (a tick already served)"
        if code == K.DYN_NOT_FINITE:
            return f"dynamics of tick {k}: a value not finite"
        if code == K.DYN_M:
            m = dyn["m_kg"]
            diagonal = [round(x, 3) for x in m.diagonal().tolist()]
            return (f"dynamics of tick {k}: m_kg diagonal {diagonal}, largest |entry| "
                    f"{np.abs(m).max():.4g}, expected a positive "
                    f"diagonal and entries within +-{self.m_max_kg:.4g} kg")
        vg = [*dyn["v_n"].tolist(), *dyn["g_n"].tolist()]
        return (f"dynamics of tick {k}: v_n, g_n {[round(x, 1) for x in vg]}, expected "
                f"within +-{self.force_max_n:.4g} N")

    def start_distance_m(self, leg_length_m: np.ndarray) -> float:
        """The largest distance of the setpoint's leg lengths from the measured ones, m."""
        return max(abs(a - b) for a, b in zip(self._sp_l, leg_length_m.tolist()))

    def start_speed_mps(self) -> float:
        """The fastest leg rate the setpoint asks, m/s."""
        return max(max(self._sp_v), -min(self._sp_v))
