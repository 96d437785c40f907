"""Benchmark of the dynamics model: M, V, G at one state along the paper trajectory at 1 kHz.

Prints microseconds per call (median and p99 over repeated passes, wall clock on this machine)
for the allocation-free hot path ``mvg_into``, the allocating ``mvg``, the direct inverse
dynamics ``forces_into``, and, beside them, the warm forward kinematics of
scripts/bench_kinematics.py and the PC's whole cycle as one call (``PcCycle.step_into``,
scripts/bench_pc_cycle.py has its paced figures), to be read against the 1 ms servo period.
Target: mvg median <= 150 us.

    python scripts/bench_dynamics.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from _timing import per_call_us, summary  # scripts/_timing.py

from pc_host.trajectory import PaperTrajectory, sample_uniform
from shared.config import load_config
from shared.dynamics import DynamicsModel, PcCycle, warm_up
from shared.kinematics import ForwardKinematics, Kinematics

TARGET_US = 150.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="passes over the trajectory")
    args = parser.parse_args()
    config = load_config()
    model = DynamicsModel(config.machine)
    sample = sample_uniform(PaperTrajectory(), 1000.0)
    poses = np.ascontiguousarray(sample.pose)
    rates = np.ascontiguousarray(sample.pose_rate)
    accs = np.ascontiguousarray(sample.pose_acc)
    lengths, leg_rates, _ = Kinematics(config.geometry).leg_motion(poses, rates, accs)
    m, v, g, u = np.empty((6, 6)), np.empty(6), np.empty(6), np.empty(6)
    warm_up()  # what a process does before it reports ready
    fk = ForwardKinematics(config.geometry, config.kinematics)
    cycle, record = PcCycle(config.machine, config.kinematics), PcCycle.new_record()

    print(f"paper trajectory at 1 kHz: {len(sample)} states, {args.repeat} passes")
    states = [(poses[i], rates[i]) for i in range(len(sample))]
    into_us = per_call_us(lambda p, r: model.mvg_into(p, r, m, v, g), states, args.repeat)
    mvg_us = per_call_us(model.mvg, states, args.repeat)
    forces_us = per_call_us(lambda p, r, a: model.forces_into(p, r, a, u),
                            [(poses[i], rates[i], accs[i]) for i in range(len(sample))],
                            args.repeat)
    fk_us = per_call_us(fk.solve_into, [(ell,) for ell in lengths], args.repeat)  # warm
    cycle_us = per_call_us(cycle.step_into, [(lengths[i], leg_rates[i], record, i)
                                             for i in range(len(sample))], args.repeat)
    print(summary("M, V, G (mvg_into, no allocation)", into_us))
    print(summary("M, V, G (mvg, new arrays)", mvg_us))
    print(summary("forces u(X, X_dot, X_ddot) (forces_into)", forces_us))
    print(summary("FK warm (solve_into)", fk_us))
    print(summary("PC cycle, one call (PcCycle.step_into)", cycle_us))
    t0 = time.perf_counter_ns()
    model.forces(poses, rates, accs)
    batch_us = (time.perf_counter_ns() - t0) / 1e3 / len(sample)
    print(f"{'forces, batch of the whole trajectory':<40} {batch_us:8.3f} us per state")
    cycle = np.median(cycle_us)
    print(f"PC cycle (median): {cycle:.2f} us = {cycle / 10:.2f} % of the 1 ms servo period "
          f"(the paper's PC: 2000-3000 us)")
    verdict = "meets" if np.median(mvg_us) <= TARGET_US else "MISSES"
    print(f"target: mvg median <= {TARGET_US:g} us: {verdict} "
          f"({np.median(mvg_us):.2f} us)")


if __name__ == "__main__":
    main()
