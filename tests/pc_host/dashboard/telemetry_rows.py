"""TELEMETRY rows for the dashboard's tests: a plain run of ticks with chosen columns."""

from __future__ import annotations

import numpy as np

from shared.records import TELEMETRY
from shared.servo_states import ServoState


def rows(ticks, state: int = ServoState.RUNNING, faults: int = 0, e_m=0.0, u_n=0.0,
         u_request_n=None, lateness_ns=0, fifo_level=50, model_age_ticks=1) -> np.ndarray:
    """TELEMETRY rows for ``ticks`` (1-d ints); the other arguments broadcast over them."""
    ticks = np.asarray(ticks, np.int64)
    r = np.zeros(ticks.size, TELEMETRY)
    fb, st = r["feedback"], r["status"]
    fb["tick"], fb["state"], fb["faults"] = ticks, state, faults
    fb["e_m"], fb["u_n"] = e_m, u_n
    r["u_request_n"] = u_n if u_request_n is None else u_request_n
    st["lateness_ns"], st["fifo_level"] = lateness_ns, fifo_level
    st["model_age_ticks"], st["model_tick"] = model_age_ticks, ticks - model_age_ticks
    r["setpoint"]["tick"] = ticks
    return r
