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

from shared.records import DYNAMICS, N_LEGS, SETPOINT

RATE_FACTOR = 4.0           # x actuator.speed_max_mps: beyond any feasible plan's rate
ACCEL_MAX_MPS2 = 1000.0     # ~100 g at a leg: no plan of this machine comes near
MODEL_FACTOR = 100.0        # x the start model's largest |M| entry, x the peak force (V, G)
_FINITE = 1e300             # a sum beyond this (or NaN) has a non-finite or absurd term


def _doubles(rec: np.ndarray, dtype: np.dtype, first: str, last: str) -> memoryview:
    """A memoryview ('d') of ``rec``'s float64 fields ``first``..``last`` (contiguous)."""
    lo = dtype.fields[first][1]
    hi = dtype.fields[last][1] + dtype.fields[last][0].itemsize
    return memoryview(rec.reshape(1).view(np.uint8))[lo:hi].cast("d")


def _finite(values: memoryview) -> bool:
    s = sum(values)     # NaN, or beyond _FINITE, if any term is non-finite (or absurd)
    return -_FINITE < s < _FINITE


class PeerLimits:
    """The bounds of the PC's values for ``config`` (``start_model``: the servo's M, V, G
    at the homing pose). ``setpoint_problem`` and ``dynamics_problem`` check the records
    ``sp`` and ``dyn`` given here (the loop's own, popped or read into)."""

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
        self._sp_all = _doubles(sp, SETPOINT, "l_d_m", "l_dd_d_mps2")
        n = N_LEGS
        self._sp_l, self._sp_v, self._sp_a = (self._sp_all[i * n:(i + 1) * n] for i in range(3))
        self._sp = sp
        self._dyn = dyn
        self._dyn_all = _doubles(dyn, DYNAMICS, "pose_m_rad", "g_n")
        m_at = (DYNAMICS.fields["m_kg"][1] - DYNAMICS.fields["pose_m_rad"][1]) // 8
        self._dyn_m = self._dyn_all[m_at:m_at + n * n]
        self._dyn_vg = self._dyn_all[m_at + n * n:]

    def setpoint_problem(self, tick: int) -> str | None:
        """What is wrong with the setpoint record for the tick ``tick`` (None: usable).
        Its own tick is checked by the caller (past: refused; this one far ahead: here)."""
        sp = self._sp
        k = int(sp["tick"])
        if k > tick + self.fifo_capacity:
            return (f"setpoint tick {k}, expected at most {tick + self.fifo_capacity} (tick "
                    f"{tick} + the FIFO's capacity)")
        if not _finite(self._sp_all):
            return f"setpoint of tick {k}: a value not finite, {self._sp_all.tolist()}"
        lengths = self._sp_l
        if min(lengths) < self.stroke_lo_m or max(lengths) > self.stroke_hi_m:
            return (f"setpoint of tick {k}: l_d_m {[round(x, 6) for x in lengths]}, expected "
                    f"within the stroke {self.stroke_lo_m:g}..{self.stroke_hi_m:g} m")
        for name, values, bound, unit in (("l_dot_d_mps", self._sp_v, self.rate_max_mps, "m/s"),
                                          ("l_dd_d_mps2", self._sp_a, self.accel_max_mps2,
                                           "m/s^2")):
            if max(values) > bound or min(values) < -bound:
                return (f"setpoint of tick {k}: {name} {[round(x, 6) for x in values]}, "
                        f"expected within +-{bound:g} {unit}")
        return None

    def dynamics_problem(self, tick: int) -> str | None:
        """What is wrong with the dynamics record read at tick ``tick`` (None: usable; an
        invalid one, ``valid`` 0, is usable: the servo ignores it)."""
        dyn = self._dyn
        valid = int(dyn["valid"])
        if valid == 0:
            return None
        if valid != 1:
            return f"dynamics valid {valid}, expected 0 or 1"
        k = int(dyn["tick"])
        if not -1 <= k <= tick:
            return f"dynamics tick {k}, expected -1..{tick} (a tick already served)"
        if not _finite(self._dyn_all):
            return f"dynamics of tick {k}: a value not finite"
        m = self._dyn_m
        if min(m[::N_LEGS + 1]) <= 0.0 or max(m) > self.m_max_kg or min(m) < -self.m_max_kg:
            return (f"dynamics of tick {k}: m_kg diagonal {[round(x, 3) for x in m[::7]]}, "
                    f"largest |entry| {max(max(m), -min(m)):.4g}, expected a positive "
                    f"diagonal and entries within +-{self.m_max_kg:.4g} kg")
        vg = self._dyn_vg
        if max(vg) > self.force_max_n or min(vg) < -self.force_max_n:
            return (f"dynamics of tick {k}: v_n, g_n {[round(x, 1) for x in vg]}, expected "
                    f"within +-{self.force_max_n:.4g} N")
        return None

    def start_distance_m(self, leg_length_m: np.ndarray) -> float:
        """The largest distance of the setpoint's leg lengths from the measured ones, m."""
        return max(abs(a - b) for a, b in zip(self._sp_l, leg_length_m.tolist()))

    def start_speed_mps(self) -> float:
        """The fastest leg rate the setpoint asks, m/s."""
        return max(max(self._sp_v), -min(self._sp_v))
