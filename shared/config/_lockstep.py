"""Settings of the lock-step harness (``[lockstep]``, pc_host.lockstep, ``spm sim``)."""

from __future__ import annotations

from dataclasses import dataclass

from shared.clock import seconds_to_ticks
from shared.config._schema import param
from shared.errors import Problem


@dataclass(frozen=True, eq=False)
class LockstepConfig:
    """One process on a virtual clock: the PC's results arrive a set number of ticks late."""

    model_delay_ticks: int = param(2, "ticks", "the model computed from the feedback of tick k "
                                   "is first used by the DSP at tick k + this (its age there; "
                                   "1: the PC answers within the tick; the paper's PC took "
                                   "2-3 ms)", ge=1, le=1000)


def lockstep_problems(config) -> list[Problem]:
    """The rule of a configuration that runs in lock-step (the harness checks it; not at
    load, where it would refuse a slow servo's configuration that never runs in lock-step):
    a model delay beyond ``supervisor.model_max_age_s`` in ticks would HOLD every run with
    MODEL_TOO_OLD (the supervisor's rule: age > max age ticks)."""
    lockstep, period_ns = config.lockstep, config.dsp.period_ns
    model_max_age_s = config.supervisor.model_max_age_s
    max_ticks = max(1, seconds_to_ticks(model_max_age_s, period_ns))
    if lockstep.model_delay_ticks <= max_ticks:
        return []
    return [Problem("lockstep.model_delay_ticks", str(lockstep.model_delay_ticks),
                    f"at most supervisor.model_max_age_s = {model_max_age_s:g} s in ticks of "
                    f"dsp.period_ns = {period_ns} ns, i.e. <= {max_ticks} (an older model "
                    "holds the servo: MODEL_TOO_OLD)")]
