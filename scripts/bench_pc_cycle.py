"""Benchmark of the PC cycle (warm FK -> X_dot -> M, V, G into the dynamics record).

Along the paper trajectory's leg lengths and rates at 1 kHz (precomputed with
Kinematics.leg_motion) it prints microseconds per call, median and p99 (wall clock on this
machine): the forward kinematics through the public API (``ForwardKinematics.solve_into``
and, for comparison, ``solve``), the compiled kernel alone, the whole cycle
``PcCycle.step_into`` hot (back to back) and inside a loop paced at 1 kHz (sleep to an
absolute deadline, spin the last 150 us, time the call alone) for a bounded run, and the
numba compilations counted during every timed part (must be 0).

    python scripts/bench_pc_cycle.py [--repeat 3] [--paced-s 5]

Targets (issue 7): FK public API <= 3.4 us median hot; the cycle <= 10 us median hot and
<= 15 us median, <= 60 us p99 paced.
"""

from __future__ import annotations

import argparse

import numpy as np
from _timing import paced_us, per_call_us, summary  # scripts/_timing.py
from numba.core import event

import shared.dynamics
from pc_host.trajectory import PaperTrajectory, sample_uniform
from shared.config import load_config
from shared.dynamics import PcCycle
from shared.kinematics import ForwardKinematics, Kinematics, kin_work_buffer
from shared.kinematics import kernels as k
from shared.numba_cache import compiled_signatures

TARGETS = {"FK public API, median hot": 3.4, "cycle, median hot": 10.0,
           "cycle, median paced": 15.0, "cycle, p99 paced": 60.0}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="passes over the trajectory")
    parser.add_argument("--paced-s", type=float, default=5.0, help="paced run, seconds")
    args = parser.parse_args()
    config = load_config()
    shared.dynamics.warm_up()  # what the host process does before it reports ready
    sample = sample_uniform(PaperTrajectory(), 1000.0)
    lengths, rates, _ = Kinematics(config.geometry).leg_motion(sample.pose, sample.pose_rate,
                                                               sample.pose_acc)
    fk = ForwardKinematics(config.geometry, config.kinematics)
    cycle, record = PcCycle(config.machine, config.kinematics), PcCycle.new_record()
    n = len(lengths)
    print(f"paper trajectory at 1 kHz: {n} samples, {args.repeat} passes hot, "
          f"{args.paced_s:g} s paced")

    before = compiled_signatures()
    with event.install_recorder("numba:compile") as compiles:
        fk_us = np.concatenate([_pass(fk, per_call_us, fk.solve_into, [(x,) for x in lengths])
                                for _ in range(args.repeat)])
        result_us = np.concatenate([_pass(fk, per_call_us, fk.solve, [(x,) for x in lengths])
                                    for _ in range(args.repeat)])
        last, pose, diag = np.zeros(6), np.empty(6), np.empty(3)
        geo, settings, work = tuple(fk.model), tuple(fk.settings), kin_work_buffer()
        kernel_us = []
        for _ in range(args.repeat):
            last[:] = 0.0
            kernel_us.append(per_call_us(
                lambda x: k.call_forward_warm(x, last, geo, settings, work, pose, diag),
                [(x,) for x in lengths]))
        kernel_us = np.concatenate(kernel_us)
        steps = [(lengths[i], rates[i], record, i) for i in range(n)]
        cycle_us = np.concatenate([_pass(cycle, per_call_us, cycle.step_into, steps)
                                   for _ in range(args.repeat)])
        cycle.reset()
        paced, late = paced_us(cycle.step_into, steps[:int(args.paced_s * 1000)])
    compilations = len(compiles.buffer) + sum(
        compiled_signatures().get(name, 0) - count for name, count in before.items())

    print(summary("FK public API (solve_into)", fk_us))
    print(summary("FK with an FkResult (solve)", result_us))
    print(summary("FK kernel alone (call_forward_warm)", kernel_us))
    print(summary("cycle hot (PcCycle.step_into)", cycle_us))
    print(summary("cycle paced at 1 kHz", paced))
    print(f"    paced run: {paced.size} ticks, {late} began after their deadline")
    print(f"numba compilations during the timed parts: {compilations}")
    figures = {"FK public API, median hot": np.median(fk_us),
               "cycle, median hot": np.median(cycle_us),
               "cycle, median paced": np.median(paced),
               "cycle, p99 paced": np.percentile(paced, 99)}
    for name, limit in TARGETS.items():
        verdict = "meets" if figures[name] <= limit else "MISSES"
        print(f"target {name} <= {limit:g} us: {verdict} ({figures[name]:.2f} us)")


def _pass(solver, timer, fn, args_list):
    """One pass from neutral: the warm start follows the trajectory as on the host."""
    solver.reset()
    return timer(fn, args_list)


if __name__ == "__main__":
    main()
