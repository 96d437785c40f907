"""Benchmark of the simulated board: one 1 ms servo cycle of the plant, substeps included.

The board holds the platform at neutral with a leg PD (the plant busy as in service: drives
on, friction rows active). Three figures per configuration, microseconds of wall clock per
cycle on this machine (median, p90, p99, max):

- ``plant cycle``: the sim port's register read + write, the write advancing the MuJoCo
  plant by 1 ms in substeps of at most ``hal.sim.timestep_s`` (the target's figure);
- ``board cycle``: the same through the device logic (Board.read + Board.write: unwrap,
  scaling, status word), what the DSP's servo tick pays;
- ``mj_step``: one bare MuJoCo step of the same model, for reference.

Target: plant cycle median <= 100 us with the default settings (Euler, 0.5 ms substeps).

    python scripts/bench_plant.py [--cycles 4000] [--all] [--set hal.sim.integrator=rk4 ...]
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np
from _timing import summary  # scripts/_timing.py

from hal import Command, create_board
from shared.config import load_config

TARGET_US = 100.0
PERIOD_NS = 1_000_000
VARIANTS = [
    ["hal.sim.integrator=euler", "hal.sim.timestep_s=0.0005"],
    ["hal.sim.integrator=euler", "hal.sim.timestep_s=0.00025"],
    ["hal.sim.integrator=implicitfast", "hal.sim.timestep_s=0.0005"],
    ["hal.sim.integrator=rk4", "hal.sim.timestep_s=0.0005"],
]


def bench(overrides: list[str], cycles: int) -> float:
    board = create_board(load_config(None, overrides), timing="lockstep")
    board.configure(0)
    board.activate()
    plant = board.port.plant
    target = plant.leg_lengths().copy()
    cmd = Command()
    cmd.enable = True
    ff = 190.0        # about the weight per leg; the PD takes the rest
    t_ns = 0

    def control(fb):
        cmd.force_n[:] = ff - 2e5 * (fb.leg_length_m - target)
        return cmd

    for _ in range(200):                                   # settle, warm caches
        board.write(t_ns, PERIOD_NS, control(board.read(t_ns, PERIOD_NS)))
        t_ns += PERIOD_NS
    board_us, plant_us = np.empty(cycles), np.empty(cycles)
    for k in range(cycles):
        t0 = time.perf_counter_ns()
        fb = board.read(t_ns, PERIOD_NS)
        t1 = time.perf_counter_ns()
        control(fb)
        t2 = time.perf_counter_ns()
        board.write(t_ns, PERIOD_NS, cmd)
        t3 = time.perf_counter_ns()
        board_us[k] = (t1 - t0 + t3 - t2) / 1e3
        t_ns += PERIOD_NS
    port, raw, codes = board.port, board._raw, board.dac_codes
    for k in range(cycles):
        t0 = time.perf_counter_ns()
        port.read_inputs(t_ns, raw)
        port.write_outputs(t_ns, PERIOD_NS, codes, 0b111111)
        plant_us[k] = (time.perf_counter_ns() - t0) / 1e3
        t_ns += PERIOD_NS
    step_us = np.empty(cycles)
    m, d = plant.model, plant.data
    m.opt.timestep = board.config.hal.sim.timestep_s
    for k in range(cycles):
        t0 = time.perf_counter_ns()
        mujoco.mj_step(m, d)
        step_us[k] = (time.perf_counter_ns() - t0) / 1e3
    drift = np.abs(plant.leg_lengths() - target).max()
    sim = board.config.hal.sim
    board.close()
    print(f"{sim.integrator}, substep {sim.timestep_s * 1e3:g} ms "
          f"({-(-PERIOD_NS // round(sim.timestep_s * 1e9))} per cycle), "
          f"{cycles} cycles, hold error {drift * 1e6:.1f} um")
    print(summary("plant cycle", plant_us))
    print(summary("board cycle", board_us))
    print(summary("mj_step", step_us))
    return float(np.median(plant_us))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, default=4000)
    ap.add_argument("--all", action="store_true", help="also the other integrators/substeps")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = ap.parse_args()
    cycles = max(100, min(args.cycles, 100_000))
    median = bench(args.set, cycles)
    if args.all:
        for variant in VARIANTS[1:]:
            bench(variant + args.set, cycles)
    verdict = "meets" if median <= TARGET_US else "misses"
    print(f"default plant cycle median {median:.1f} us {verdict} the target of {TARGET_US:g} us")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
