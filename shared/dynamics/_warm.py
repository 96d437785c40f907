"""Load every dynamics kernel and run it once, before a process reports ready."""

from __future__ import annotations

import numpy as np

import shared.kinematics
from shared.config import Config
from shared.dynamics import _assemble as asm
from shared.dynamics._cycle import PcCycle
from shared.dynamics._tuples import dyn_model_args, dyn_model_of, dyn_work_buffer


def warm_up() -> None:
    """Run each compiled entry point once on the default machine (the kinematics' too).

    The first call compiles or loads each (``shared.numba_cache.entry``); the run touches
    their code and data pages. For ``spm warm-up`` and tests. Idempotent.
    """
    shared.kinematics.warm_up()
    config = Config()
    model, buf = dyn_model_args(dyn_model_of(config.machine)), dyn_work_buffer()
    x, m, v, g = np.zeros(6), np.empty((6, 6)), np.empty(6), np.empty(6)
    asm.call_mvg(x, x, model, buf, m, v, g)
    asm.call_forces(x, x, x, model, buf, v)
    xs = np.zeros((1, 6))
    asm.call_mvg_batch(xs, xs, model, buf, np.empty((1, 6, 6)), np.empty((1, 6)),
                       np.empty((1, 6)))
    asm.call_forces_batch(xs, xs, xs, model, buf, np.empty((1, 6)))
    cycle = PcCycle(config.machine, config.kinematics)
    cycle.step_into(config.geometry.leg_lengths_m(), x, cycle.new_record(), 0)
