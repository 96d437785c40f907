"""The PC's cycle behind one compiled call: ``PcCycle.step_into`` (see _cycle_kernel)."""

from __future__ import annotations

import time

import numpy as np

from shared.config import KinematicsSettings, Machine
from shared.dynamics import _cycle_kernel as ck
from shared.dynamics._tuples import dyn_model_args, dyn_model_of
from shared.kinematics import fk_settings_of
from shared.records import DYNAMICS, new_record


def _six(x) -> np.ndarray:
    """C-contiguous float64 of ``x``, or six NaNs (INVALID_INPUT) if it cannot be one."""
    try:
        return np.ascontiguousarray(x, dtype=float)
    except (ValueError, TypeError):
        return np.full(6, np.nan)


class PcCycle:
    """Measured leg lengths and rates -> pose, pose rate, M, V, G in a dynamics-mailbox record.

    ``step_into(l_m, l_dot_mps, out, tick)`` runs the warm-started Newton-Raphson forward
    kinematics, the velocity FK X_dot = J^-1 l_dot and eq. (6)'s M, V, G as one compiled
    call and writes every field of ``out``, a 0-d ``DYNAMICS`` array (``new_record``;
    for a row of an array of records, pass ``records[i, ...]``). It returns the status
    (``shared.kinematics.FkStatus`` values) and never raises on its inputs: on a failure the
    record is "not valid" (``valid`` 0, the warm start as pose, zeros elsewhere, no NaN) and
    the warm start is kept for the next cycle. Only an ``out`` of the wrong dtype or shape,
    a wiring error found at the first call, raises TypeError.

    The machine and the solver settings are fixed at construction; the work buffer and the
    warm start are the instance's own (one instance per thread). No clock is read but the
    wall time of the step itself, into ``compute_ns``.
    """

    def __init__(self, machine: Machine, kinematics_settings: KinematicsSettings,
                 start_pose: np.ndarray | None = None):
        self.machine = machine
        self.model = dyn_model_of(machine)
        self.settings = fk_settings_of(kinematics_settings)
        self._model, self._fk = dyn_model_args(self.model), tuple(self.settings)
        self._buffer = np.zeros(ck.CYCLE_WORK_SIZE)
        self._last = np.zeros(6)
        self.reset(start_pose)

    @staticmethod
    def new_record() -> np.ndarray:
        """A zeroed 0-d DYNAMICS record."""
        return new_record(DYNAMICS)

    @property
    def last_pose(self) -> np.ndarray:
        """The warm start: the last converged pose (a copy), m and rad."""
        return self._last.copy()

    def reset(self, pose: np.ndarray | None = None) -> None:
        """Set the warm start to ``pose`` (default: neutral); ValueError unless six finite
        numbers."""
        if pose is None:
            self._last[:] = 0.0
            return
        p = np.asarray(pose, dtype=float)
        if p.shape != (6,) or not np.all(np.isfinite(p)):
            raise ValueError(f"PcCycle warm-start pose: found {p!r}, expected six finite numbers")
        self._last[:] = p

    def step_into(self, l_m: np.ndarray, l_dot_mps: np.ndarray, out: np.ndarray,
                  tick: int) -> int:
        """One cycle from the feedback of DSP tick ``tick`` into ``out``; the status.

        l_m (6,) leg lengths, m; l_dot_mps (6,) leg rates, m/s. Allocation-free for
        C-contiguous float64 inputs; others are converted (slow path).
        """
        t0 = time.perf_counter_ns()
        try:
            status = ck.call_cycle(l_m, l_dot_mps, tick, self._model, self._fk, self._buffer,
                                   self._last, out)
        except TypeError:
            status = self._step_converted(l_m, l_dot_mps, out, tick)
        out["compute_ns"] = time.perf_counter_ns() - t0
        return status

    def _step_converted(self, l_m, l_dot_mps, out, tick) -> int:
        if not (isinstance(out, np.ndarray) and out.dtype == DYNAMICS
                and out.shape == () and out.flags.c_contiguous and out.flags.writeable):
            raise TypeError(f"PcCycle.step_into: out: found "
                            f"{getattr(out, 'dtype', type(out).__name__)!r} of shape "
                            f"{getattr(out, 'shape', None)}, expected a writeable 0-d array of "
                            "the DYNAMICS dtype (PcCycle.new_record())") from None
        try:
            tick = int(tick)
        except (TypeError, ValueError):
            raise TypeError(f"PcCycle.step_into: tick: found {tick!r}, expected an integer "
                            "(the DSP tick of the feedback)") from None
        return ck.call_cycle(_six(l_m), _six(l_dot_mps), tick, self._model, self._fk,
                             self._buffer, self._last, out)
