"""Benchmark of the DSP servo inside its running 1 ms loop, beside the machine's floor.

Phases, paced alike (absolute deadlines, sleep to 200 us before each, then spin; the
real-time settings of shared.realtime where permitted: SCHED_FIFO 50, mlockall, the CPU
wake-up latency request only if asked), alternated over ``--rounds`` rounds (a host stall
lands in a few ms of one phase: alternating spreads what the machine does over all of them
alike), each ``--seconds`` in all:

- ``floor``: a bare loop that only waits for its deadlines (shared.latency.measure_floor):
  the lateness and the missed deadlines this machine imposes whatever runs;
- ``loopback``: the servo RUNNING on the ``loopback`` board (device logic, no physics),
  holding a slow sine from the setpoint FIFO, its PC side (beat, push) in the same thread;
- ``sim``: the same on the simulated board in real time; the plant's share (its register
  read and write, which advance MuJoCo) is timed apart.

Figures are microseconds (p50, p99, p99.9, max) over all rounds. Targets (issue 10): compute
with loopback median <= 30 us, p99 <= 150 us; lateness p99 <= 100 us; overruns <= 1.5 x the
floor's. A hot figure (the tick alone, back to back) is printed for reference.

    PYTHONPATH=$PWD .venv/bin/python scripts/bench_servo.py [--seconds 10] [--rounds 5]
        [--boards loopback,sim] [--stages] [--rt-priority N] [--cpu N] [--no-mlock]
        [--cpu-latency-us N]
"""

from __future__ import annotations

import argparse
import dataclasses
import gc
import os
import time
from dataclasses import dataclass

import numpy as np

from dsp_node import ServoCore, ServoLoop, start_model
from dsp_node._process import warm_up
from dsp_node._timing import LoopTiming
from hal import create_board
from shared import realtime
from shared.clock import now_ns, seconds_to_ticks
from shared.config import load_config
from shared.dpram import Command, Dpram, Side
from shared.latency import (
    Quantiles,
    Recorder,
    measure_floor,
    new_histogram,
    rate_ratio,
    record_all,
)
from shared.records import DYNAMICS, SETPOINT
from shared.servo_states import fault_names, state_name

# Issue 10's targets with the loopback board: us, and the overruns' ratio to the floor's.
TARGETS = {"compute p50": 30.0, "compute p99": 150.0, "lateness p99": 100.0,
           "overruns / floor": 1.5}


class _Stopwatch:
    """Times every call of ``owner.name`` (replaced by a timed wrapper) into a preallocated
    array, ns: a histogram's record inside the tick would count its own microseconds into
    the figures around it. ``restart`` forgets; ``ns`` the calls timed since."""

    def __init__(self, owner, name: str, capacity: int):
        self._call = getattr(owner, name)
        self._ns = np.zeros(capacity, np.int64)
        self.n = 0
        setattr(owner, name, self)

    def __call__(self, *args):
        t0 = time.perf_counter_ns()
        out = self._call(*args)
        n = self.n
        if n < self._ns.size:
            self._ns[n] = time.perf_counter_ns() - t0
            self.n = n + 1
        return out

    @property
    def ns(self) -> np.ndarray:
        return self._ns[:self.n]

    def restart(self) -> None:
        self.n = 0


def _histogram(ns: np.ndarray):
    h = new_histogram()
    record_all(h, np.maximum(ns, 1))
    return h


class _BenchLoop(ServoLoop):
    """The servo loop with its PC in the same thread: a heartbeat and one setpoint a tick."""

    def __init__(self, config, board, dpram, pc, l0):
        super().__init__(config, board, dpram)
        self.pc, self.l0 = pc, l0
        self.entry = np.zeros((), SETPOINT)
        self.k = 0
        self.feeding = False        # set with the RUN (a pre-fill in IDLE would be stale)
        # The PC's model: the start model, re-stamped every 3 ticks (its content is not
        # what is measured here; its age is, and it must stay fresh)
        self.model = np.zeros((), DYNAMICS)
        self.model["m_kg"], self.model["v_n"], self.model["g_n"] = start_model(config)
        self.model["valid"] = 1

    def tick(self, t_ns, lateness_ns):
        pc, e = self.pc, self.entry
        if self.k % 50 == 0:
            pc.beat(t_ns)
        w = 2 * np.pi * 0.5
        t = self.k * 1e-3
        e["l_d_m"] = self.l0 + 0.002 * np.sin(w * t)
        e["l_dot_d_mps"] = 0.002 * w * np.cos(w * t)
        e["l_dd_d_mps2"] = -0.002 * w * w * np.sin(w * t)
        level = pc.setpoints.level()
        if self.feeding and level < 8:
            # Stamped for the tick that pops it (one a tick, after those waiting), from the
            # RUN on, as a PC feeds: the DSP refuses a setpoint stamped for a tick it served.
            e["tick"] = self.core.tick + level
            pc.setpoints.push(e)
        if self.k % 3 == 0:
            self.model["tick"] = self.core.tick
            pc.dynamics.write(self.model)
        self.k += 1
        # The PC is another process on the machine: its work here is not the servo's, so the
        # tick (and its compute, read -> write) starts after it.
        super().tick(self.clock.now_ns(), lateness_ns)


@dataclass
class Phase:
    """One servo phase: the loop's timing, the stages timed inside it (name -> ns a tick:
    ``core.step`` always; the sim port's read + write as ``plant``; with ``stages`` the
    board's and the port's calls too), and the servo's state and faults at its end."""

    timing: LoopTiming
    stages: dict[str, np.ndarray]
    state: int
    faults: int


def servo(config, board_name: str, seconds: float, stages: bool = False) -> Phase:
    """The servo RUNNING for ``seconds`` on ``board_name`` in real time. The loopback board
    is a velocity-mode drive with no physics: a force law does not track on it, so its phase
    runs with the following-error limit at its widest (1 m), or the motion supervision would
    stop it (FOLLOWING_ERROR) within a second; what it measures is the tick's cost."""
    if board_name == "loopback":
        config = dataclasses.replace(config, supervisor=dataclasses.replace(
            config.supervisor, ferror_m=1.0, min_ferror_m=1.0))
    board = create_board(config, board_name, timing="realtime")
    dsp = Dpram.create(config.dpram, Side.DSP)
    pc = Dpram.attach(config.dpram, Side.PC)
    try:
        board.configure(now_ns())
        warm_up(config, board)
        loop = _BenchLoop(config, board, dsp, pc, config.geometry.leg_lengths_m())
        n = seconds_to_ticks(seconds, config.dsp.period_ns) + 1000
        port = board.port
        watches = {"core.step": _Stopwatch(loop.core, "step", n)}
        if stages:
            watches["Board.read"] = _Stopwatch(board, "read", n)
            watches["Board.write"] = _Stopwatch(board, "write", n)
        if stages or board_name == "sim":
            watches["port read"] = _Stopwatch(port, "read_inputs", n)
            watches["port write"] = _Stopwatch(port, "write_outputs", n)
        board.activate()
        pc.beat(now_ns())
        loop.serve(200)                      # IDLE, liveness seen
        pc.post_command(Command.ARM)
        loop.serve(50)
        loop.feeding = True
        pc.post_command(Command.RUN)
        loop.serve(50)
        loop.timing = LoopTiming()
        for w in watches.values():
            w.restart()
        loop.serve(seconds_to_ticks(seconds, config.dsp.period_ns))
        timing, state, faults = loop.timing, loop.core.state, loop.core.faults
        ticks = min(w.n for w in watches.values())     # each is called once a tick
        split = {name: w.ns[:ticks].copy() for name, w in watches.items()}
        if board_name == "sim":
            split["plant"] = split["port read"] + split["port write"]
            if not stages:
                del split["port read"], split["port write"]
        loop.timing = LoopTiming()
        loop.stop()
        return Phase(timing, split, state, faults)
    finally:
        board.close()
        pc.close()
        dsp.close()


def hot_board(config, n: int = 5000) -> tuple[Quantiles, Quantiles]:
    """The loopback board's read and write alone, back to back (device logic + port)."""
    from hal import Command as BoardCommand

    board = create_board(config, "loopback")
    board.configure(0)
    board.activate()
    cmd = BoardCommand()
    cmd.force_n, cmd.enable = np.linspace(-100.0, 100.0, 6), True
    r, w = Recorder(), Recorder()
    for k in range(1, n):
        t0 = time.perf_counter_ns()
        board.read(k * 1_000_000, 1_000_000)
        t1 = time.perf_counter_ns()
        board.write(k * 1_000_000, 1_000_000, cmd)
        t2 = time.perf_counter_ns()
        r.record(t1 - t0)
        w.record(t2 - t1)
    board.close()
    return Quantiles.of(r), Quantiles.of(w)


def hot(config, n: int = 5000) -> Quantiles:
    core = ServoCore(config)
    board = create_board(config, "loopback")
    board.configure(0)
    fb = board.read(0, 1_000_000).record
    sp = np.zeros((), SETPOINT)
    sp["l_d_m"] = fb["leg_length_m"]
    t = Recorder()
    for k in range(n):
        t0 = time.perf_counter_ns()
        core.step(fb, sp, None, 0, True, k * 1_000_000)
        t.record(time.perf_counter_ns() - t0)
    board.close()
    return Quantiles.of(t)


def _fmt(q: Quantiles) -> str:
    return q.line("").lstrip()


def _merged(hists):
    """One HdrHistogram of several (the rounds of one phase)."""
    total = new_histogram()
    for h in hists:
        total.add(h)
    return total


def _at_least(h, value: int) -> int:
    """Values recorded in ``h`` at ``value`` or above (to its 3 significant digits)."""
    return sum(it.count_at_value_iterated_to for it in h.get_recorded_iterator()
               if h.get_highest_equivalent_value(it.value_iterated_to) >= value)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=10.0,
                    help="seconds of each phase in all (split over the rounds; default 10)")
    ap.add_argument("--rounds", type=int, default=5,
                    help="floor and servo phases alternate this many times (default 5)")
    ap.add_argument("--boards", default="loopback,sim",
                    help="the servo phases of a round, in order (default loopback,sim; any "
                         "board of hal.create_board, a plugin's too)")
    ap.add_argument("--stages", action="store_true",
                    help="time Board.read, Board.write and the port's calls inside the tick "
                         "too (the timers add to the compute figure: not for the targets)")
    realtime.add_arguments(ap, priority=50)
    args = ap.parse_args()
    if args.rounds < 1 or args.seconds <= 0:
        ap.error(f"found --rounds {args.rounds} --seconds {args.seconds:g}, expected >= 1 "
                 "and > 0")
    instance = f"bench-servo-{os.getpid()}"
    config = load_config(overrides=[f'dpram.instance="{instance}"'])
    period, block_s = config.dsp.period_ns, args.seconds / args.rounds
    rt = realtime.apply(realtime.options_of(args))
    print(f"real-time settings refused: {'; '.join(rt.refused) or 'none'}; "
          f"{args.rounds} rounds of {block_s:g} s a phase")
    fifo = ("not asked" if args.rt_priority == 0 else
            "refused" if any("SCHED_FIFO" in r for r in rt.refused) else "granted")
    qos = "not held" if rt.cpu_latency_us is None else f"held at {rt.cpu_latency_us} us"
    print(f"SCHED_FIFO here: {fifo}; CPU wake-up latency request (PM QoS): {qos}")
    print(f"hot tick (core.step alone, loopback feedback): {_fmt(hot(config))}")
    r, w = hot_board(config)
    print(f"hot loopback Board.read: {_fmt(r)}")
    print(f"hot loopback Board.write: {_fmt(w)}")
    boards = args.boards.split(",")
    gc.collect()
    gc.freeze()
    gc.disable()
    floors, runs = [], {name: [] for name in boards}
    try:
        # The floor and the servo phases alternate in short rounds, so that what the
        # machine does meanwhile (a host stall lands in a few ms of one phase) falls on both
        # alike, and their sums are compared.
        for _ in range(args.rounds):
            floors.append(measure_floor(block_s, period))
            for name in boards:
                runs[name].append(servo(config, name, block_s, args.stages))
    finally:
        gc.enable()
        rt.release()
    floor_overruns = sum(f.overruns for f in floors)
    print(f"floor: a bare paced loop, {sum(f.ticks for f in floors)} ticks: "
          f"{floor_overruns} deadlines missed (rounds: {[f.overruns for f in floors]}), "
          f"{sum(f.gaps_1ms for f in floors)} wake-ups >= 1 ms late, "
          f"{sum(f.gaps_10ms for f in floors)} >= 10 ms, worst "
          f"{max(f.lateness.max for f in floors) / 1e6:.2f} ms; lateness p99 by round "
          f"{[round(f.lateness.p99 / 1e3, 1) for f in floors]} us")
    rows = {}
    for name in boards:
        phases = runs[name]
        overruns = [p.timing.overruns for p in phases]
        lat_h = _merged(p.timing.lateness for p in phases)
        lat, gaps = Quantiles.of(lat_h), _at_least(lat_h, 1_000_000)
        comp = Quantiles.of(_merged(p.timing.compute for p in phases))
        ends = sorted({" ".join([state_name(p.state), *fault_names(p.faults)]) for p in phases})
        print(f"{name:<9} ticks {sum(p.timing.ticks for p in phases):6d}  overruns "
              f"{sum(overruns):5d} (rounds: {overruns}), {gaps} wake-ups >= 1 ms late  "
              f"(at the ends: {', '.join(ends)})")
        print(f"  lateness    {_fmt(lat)}")
        print(f"  compute     {_fmt(comp)}  (read -> write)")
        for stage in phases[0].stages:
            q = Quantiles.of(_histogram(np.concatenate([p.stages[stage] for p in phases])))
            print(f"  {stage:<11} {_fmt(q)}")
        rows[name] = (sum(overruns), gaps, lat, comp)
    if "loopback" not in rows:
        return
    over, gaps, lat, c = rows["loopback"]
    floor_gaps = sum(f.gaps_1ms for f in floors)
    found = {"compute p50": c.p50 / 1e3, "compute p99": c.p99 / 1e3,
             "lateness p99": lat.p99 / 1e3}
    print("targets (loopback): " + ", ".join(
        f"{k} {v:.1f} <= {TARGETS[k]:g} us {'met' if v <= TARGETS[k] else 'NOT MET'}"
        for k, v in found.items()))
    # Missed deadlines come in a few host stalls of random length (one 30 ms stall is 30 of
    # them), so their ratio over seconds is mostly chance; the stalls themselves (wake-ups
    # >= 1 ms late) are roughly Poisson events, and their rate ratio has an exact interval.
    ratio, lo, hi = rate_ratio(gaps, floor_gaps)
    limit = TARGETS["overruns / floor"]
    missed = over / max(floor_overruns, 1)
    where = ("the whole interval is within the target" if hi <= limit else
             "the whole interval is beyond the target" if lo > limit else
             "the interval straddles the target: more seconds narrow it")
    print(f"overruns (loopback): {over} deadlines missed vs the floor's {floor_overruns} in "
          f"as many ticks, ratio {missed:.2f} <= {limit:g} "
          f"{'met' if missed <= limit else 'NOT MET'}; the stalls behind them (wake-ups "
          f">= 1 ms late) {gaps} vs {floor_gaps}: rate ratio {ratio:.2f}, 95 % interval "
          f"{lo:.2f} .. {hi:.2f} ({where})")


if __name__ == "__main__":
    main()
