"""The report's ``timing`` block: how punctually the run ran, from the telemetry's status.

Quantiles are ``shared.latency``'s (HdrHistogram, 3 significant digits: the same figures
the DSP loop and the PC host print live). Lateness and compute time count every tick
logged; the model age only RUNNING ticks with a PC model (not the start model); overruns
are the DSP's running count, first to last tick logged.
"""

from __future__ import annotations

import numpy as np

from shared.latency import Quantiles, new_histogram, record_all
from shared.servo_states import ServoState, pc_model_rows


def quantiles(values: np.ndarray) -> dict:
    """count, p50, p99, max of non-negative integer ``values`` (negative ones count as 0)."""
    h = new_histogram()
    record_all(h, values)
    return Quantiles.of(h).as_dict()


def timing_block(telemetry: np.ndarray, dynamics: np.ndarray, meta: dict) -> dict:
    """The timing figures of a run (ns unless named otherwise), with ``meta["timing"]``."""
    fb, st = telemetry["feedback"], telemetry["status"]
    ticks = np.asarray(fb["tick"])
    running = fb["state"] == ServoState.RUNNING
    gaps = np.diff(ticks) - 1
    out = {
        "ticks": int(len(ticks)),
        "ticks_missing": int(gaps[gaps > 0].sum()),
        "lateness_ns": quantiles(st["lateness_ns"]),
        "exec_ns": quantiles(st["exec_ns"]),
        "overruns": int(st["overruns"][-1] - st["overruns"][0]) if len(ticks) else 0,
        "model_age_ticks": quantiles(st["model_age_ticks"][pc_model_rows(telemetry)]),
        "fifo_level_min": int(st["fifo_level"][running].min()) if running.any() else None,
        "pc_models": int(len(dynamics)),
        "pc_models_invalid": int((dynamics["valid"] == 0).sum()),
        "pc_compute_ns": quantiles(dynamics["compute_ns"]),
    }
    extra = meta.get("timing")
    if isinstance(extra, dict):
        out["meta"] = extra
    return out
