"""The report's ``timing`` block: how punctually the run ran, from the telemetry's status,
gathered chunk by chunk (``Timing.add`` the telemetry's chunks, ``add_models`` those of
the models, in row order; ``result``).

Quantiles are ``shared.latency``'s (HdrHistogram, 3 significant digits: the same figures
the DSP loop and the PC host print live). Lateness and compute time count every tick
logged; the model age only RUNNING ticks with a PC model (not the start model); overruns
are the DSP's running count, first to last tick logged.
"""

from __future__ import annotations

import numpy as np

from shared.latency import Quantiles, new_histogram, record_all
from shared.servo_states import ServoState, pc_model_rows


def hdr_counts(h) -> tuple[np.ndarray, np.ndarray]:
    """(values, counts) of the bins an HdrHistogram recorded into (for a figure): its counts
    array read at once (hdrh's own iterator is a Python step a bin, 0.3 s for a run)."""
    counts = np.ctypeslib.as_array(h.counts)[:h.counts_len]
    index = np.flatnonzero(counts)
    values = np.array([h.get_value_from_index(int(i)) for i in index], dtype=np.int64)
    return values, counts[index].astype(np.int64)


class Timing:
    """The timing figures of a run (ns unless named otherwise)."""

    def __init__(self):
        self.hist = {key: new_histogram() for key in ("lateness_ns", "exec_ns",
                                                      "model_age_ticks", "pc_compute_ns")}
        self.ticks = self.missing = 0
        self.last_tick = None
        self.overruns = [None, None]
        self.fifo_min = None
        self.models = self.models_invalid = 0

    def add(self, tel: np.ndarray) -> None:
        if not len(tel):
            return
        fb, st = tel["feedback"], tel["status"]
        ticks = np.asarray(fb["tick"], dtype=np.int64)
        if self.last_tick is not None:
            ticks = np.concatenate([[self.last_tick], ticks])
        gaps = np.diff(ticks) - 1
        self.missing += int(gaps[gaps > 0].sum())
        self.last_tick = int(ticks[-1])
        self.ticks += len(tel)
        record_all(self.hist["lateness_ns"], st["lateness_ns"])
        record_all(self.hist["exec_ns"], st["exec_ns"])
        record_all(self.hist["model_age_ticks"], st["model_age_ticks"][pc_model_rows(tel)])
        if self.overruns[0] is None:
            self.overruns[0] = int(st["overruns"][0])
        self.overruns[1] = int(st["overruns"][-1])
        running = fb["state"] == ServoState.RUNNING
        if running.any():
            low = int(st["fifo_level"][running].min())
            self.fifo_min = low if self.fifo_min is None else min(self.fifo_min, low)

    def add_models(self, dynamics: np.ndarray) -> None:
        self.models += len(dynamics)
        self.models_invalid += int((dynamics["valid"] == 0).sum())
        record_all(self.hist["pc_compute_ns"], dynamics["compute_ns"])

    def result(self, meta: dict) -> dict:
        q = {key: Quantiles.of(h).as_dict() for key, h in self.hist.items()}
        out = {
            "ticks": self.ticks,
            "ticks_missing": self.missing,
            "lateness_ns": q["lateness_ns"],
            "exec_ns": q["exec_ns"],
            "overruns": self.overruns[1] - self.overruns[0] if self.ticks else 0,
            "model_age_ticks": q["model_age_ticks"],
            "fifo_level_min": self.fifo_min,
            "pc_models": self.models,
            "pc_models_invalid": self.models_invalid,
            "pc_compute_ns": q["pc_compute_ns"],
        }
        extra = meta.get("timing")
        if isinstance(extra, dict):
            out["meta"] = extra
        return out
