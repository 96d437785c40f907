"""The run's own account for run.json: what ran, how it ended, the PC's timing figures."""

from __future__ import annotations

import dataclasses
import time


def run_meta(config, trajectory, *, mode: str, plant: str, step: bool,
             duration_s: float | None, outcome: str, exit_code: int, host, started: float,
             dsp_log: str = "", dsp_timing: dict | None = None) -> dict:
    """JSON-safe metadata of one run. ``host``: the PC's RunReport (lock-step: the
    harness's; None if the run ended before it had one); ``started``: wall time
    (time.time()) the run began; ``dsp_log``: what the DSP process printed (real time), its
    timing summary included; ``dsp_timing``: its timing summary as it wrote it (the whole
    loop's lateness, compute, overruns, and the floor)."""
    rep = {} if host is None else dataclasses.asdict(host)
    meta = {
        "mode": mode,
        "plant": plant,
        "trajectory": trajectory.name,
        "step": bool(step),
        "duration_s": duration_s,
        "period_ns": int(config.dsp.period_ns),
        "instance": config.dpram.instance,
        "outcome": outcome,
        "exit_code": int(exit_code),
        "state": rep.get("state", ""),
        "faults": list(rep.get("faults", [])),
        "phases": rep.get("phases", {}),
        "started_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(started)),
        "wall_s": round(time.time() - started, 3),
        "pc": {k: rep[k] for k in ("pushed", "models", "ticks", "max_error_m", "resumes",
                                   "stalls", "stall_count", "longest_gap_s",
                                   "offload_dropped", "feeding_priority") if k in rep},
        # The report's timing block carries this beside its own figures from the telemetry.
        "timing": {name: rep[key] for name, key in (
            ("pc_cycle_ns", "cycle_ns"), ("pc_model_age_ticks", "model_age_ticks"),
            ("pc_cpu_share", "cpu_share"), ("telemetry_read", "telemetry_read"),
            ("telemetry_lost", "telemetry_lost"), ("wall_s", "wall_s")) if key in rep},
    }
    meta["timing"].setdefault("wall_s", meta["wall_s"])   # a run stopped early: the whole call
    if dsp_timing is not None:
        meta["timing"]["dsp"] = dsp_timing
    if dsp_log:
        meta["dsp_log"] = dsp_log.strip().splitlines()[-20:]
    return meta
