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

    The eager signatures compiled or loaded the kernels at import; the run touches their
    code and data pages, so the first cycle of a real-time loop pays for neither. Idempotent.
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
