"""Benchmark of the kinematics: IK, warm FK along the paper trajectory at 1 kHz, cold FK.

Prints microseconds per call (median and p99 over repeated runs, wall clock on this machine)
and the Newton iteration statistics; warm FK both through the hot path ``solve_into``
(status, pose left in the solver's arrays) and through ``solve`` (an FkResult per call).
For comparison it also times one Newton step written in plain numpy, which is what the
compiled kernel replaces.

    python scripts/bench_kinematics.py [--repeat 5]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from _timing import per_call_us, summary  # scripts/_timing.py

from pc_host.trajectory import PaperTrajectory, sample_uniform
from shared import geometry
from shared.config import load_config
from shared.kinematics import ForwardKinematics, Kinematics, warm_up

DEG = np.pi / 180.0


def numpy_newton_step(config, pose, la):
    """One Newton step of eqs. (1)-(2) in plain numpy (the reference the kernel replaces)."""
    leg = geometry.legs(config.geometry, pose)
    jac = geometry.pose_jacobian(geometry.twist_jacobian(leg.offsets_m, leg.directions),
                                 pose[4], pose[5])
    l = leg.lengths_m
    return pose - np.linalg.solve(2 * l[:, None] * jac, l * l - la * la)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="passes over the trajectory")
    args = parser.parse_args()
    config = load_config()
    kin = Kinematics(config.geometry)
    sample = sample_uniform(PaperTrajectory(), 1000.0)
    lengths = kin.leg_lengths(sample.pose)
    fk = ForwardKinematics(config.geometry, config.kinematics)
    warm_up()  # what a process does before it reports ready

    print(f"paper trajectory at 1 kHz: {len(sample)} samples, {args.repeat} passes")
    ik_us = np.concatenate([per_call_us(kin.leg_lengths, [(x,) for x in sample.pose])
                            for _ in range(args.repeat)])
    print(summary("IK, one pose (6 lengths)", ik_us))
    t0 = time.perf_counter_ns()
    kin.leg_lengths(sample.pose)
    batch_us = (time.perf_counter_ns() - t0) / 1e3 / len(sample)
    print(f"{'IK, batch of the whole trajectory':<38} {batch_us:8.3f} us per pose")

    warm_us, iterations, residuals = [], [], []
    for _ in range(args.repeat):
        fk.reset()
        us = np.empty(len(lengths))
        for i, l in enumerate(lengths):
            t0 = time.perf_counter_ns()
            result = fk.solve(l)
            us[i] = (time.perf_counter_ns() - t0) / 1e3
            iterations.append(result.iterations)
            residuals.append(result.residual_m)
        warm_us.append(us)
    warm_us = np.concatenate(warm_us)
    iterations = np.array(iterations)
    into_us = []
    for _ in range(args.repeat):
        fk.reset()
        into_us.append(per_call_us(fk.solve_into, [(x,) for x in lengths]))
    print(summary("FK warm, hot path (solve_into)", np.concatenate(into_us)))
    print(summary("FK warm, along the paper trajectory", warm_us))
    counts = np.bincount(iterations)
    print(f"    iterations: median {np.median(iterations):g}, p99 {np.percentile(iterations, 99):g}"
          f", max {iterations.max()}; histogram " +
          ", ".join(f"{k}: {c}" for k, c in enumerate(counts) if c))
    print(f"    residual: max {np.max(residuals):.2e} m "
          f"(tolerance {config.kinematics.fk_tolerance_m:g} m)")

    rng = np.random.default_rng(0)
    cold_poses = rng.uniform(-1, 1, (2000, 6)) * np.array([0.03, 0.03, 0.03, 10 * DEG,
                                                           10 * DEG, 10 * DEG])
    cold_lengths = kin.leg_lengths(cold_poses)
    cold = ForwardKinematics(config.geometry, config.kinematics)
    neutral = np.zeros(6)
    cold_us = per_call_us(cold.solve_from, [(l, neutral) for l in cold_lengths])
    cold_it = np.array([cold.solve_from(l, neutral).iterations for l in cold_lengths])
    print(summary("FK cold, from neutral (+-30 mm, +-10 deg)", cold_us))
    print(f"    iterations: median {np.median(cold_it):g}, max {cold_it.max()}")

    step_us = per_call_us(lambda x, la: numpy_newton_step(config, x, la),
                          [(sample.pose[i], lengths[i]) for i in range(0, len(sample), 5)])
    print(summary("for comparison: one numpy Newton step", step_us))
    print(f"ratio numpy step / compiled warm solve (median): "
          f"{np.median(step_us) / np.median(warm_us):.1f}x")


if __name__ == "__main__":
    main()
