"""Host gaps provoked on virtual time: the real loop shell (ServoLoop) and the simulated board
in real time, on a clock that stalls once, with its PC (heartbeat, setpoints, the dynamics
model of the measured state) in the same thread. The gap tests and the figures of
docs/servo.md ("Timing and the overrun policy") come from here:

    PYTHONPATH=$PWD .venv/bin/python -m tests.dsp_node.gaps

prints, for gaps of several lengths at the fastest point of ``ptp:z=10mm,T=1``, how far the
platform moved with the last command held and the largest tracking error afterwards.
"""

from __future__ import annotations

import os

import numpy as np

from dsp_node._loop import ServoLoop
from hal import create_board
from shared.clock import VirtualClock
from shared.config import load_config
from shared.dpram import Command, Dpram, Side
from shared.dynamics import PcCycle
from tests.dsp_node.lockstep import min_jerk, setpoints

PERIOD_NS = 1_000_000


class GapClock(VirtualClock):
    """Virtual time whose wake-up number ``at`` comes ``gap_ns`` late (one host stall), of
    which the host is seen to have stolen ``stolen_ns`` (``steal``, a meter for ServoLoop).
    ``in_tick``: the gap falls after that wake-up instead, before the ``in_tick``-th reading
    of the clock (the loop reads it for the tick's time, 1, then for the write, 2: between
    the board's read and write)."""

    def __init__(self, at: int, gap_ns: int, stolen_ns: int = 0, in_tick: int = 0):
        super().__init__()
        self.at, self.gap_ns, self.n = at, gap_ns, 0
        self.steal = FakeSteal()
        self.stolen_ns = stolen_ns
        self.in_tick, self._reads = in_tick, 0

    def _gap(self) -> None:
        self.advance(self.gap_ns)
        self.steal.pending += self.stolen_ns

    def sleep_until_ns(self, deadline_ns: int) -> int:
        self.n += 1
        if self.n == self.at:
            if self.in_tick:
                self._reads = self.in_tick
            else:
                self.advance(max(0, deadline_ns - self.t_ns))
                self._gap()
        return super().sleep_until_ns(deadline_ns)

    def now_ns(self) -> int:
        if self._reads:
            self._reads -= 1
            if self._reads == 0:
                self._gap()
        return self.t_ns


class FakeSteal:
    """A StealMeter whose steal is what a test adds to ``pending``."""

    available = True

    def __init__(self) -> None:
        self.pending = 0

    def stolen_ns(self) -> int:
        stolen, self.pending = self.pending, 0
        return stolen


class FedLoop(ServoLoop):
    """The loop with its PC in the same thread: a beat every tick, the FIFO topped up from
    ``sps`` (SETPOINT records) to the host's lookahead, the model of the last feedback every
    tick."""

    def __init__(self, config, board, dsp, pc, sps, clock):
        super().__init__(config, board, dsp, clock=clock, liveness_ticks=10,
                         steal=getattr(clock, "steal", None))
        self.pc, self.sps, self.next_sp = pc, sps, 0
        # As the PC's: [host] lookahead_s of setpoints ahead (a gap's missed ones are dropped).
        self.lookahead = round(config.host.lookahead_s * 1e9 / config.dsp.period_ns)
        self.cycle = PcCycle(config.machine, config.kinematics)
        self.model = PcCycle.new_record()
        self.entry = np.zeros((), sps.dtype)

    def tick(self, t_ns: int, lateness_ns: int) -> None:
        pc = self.pc
        pc.beat(t_ns)
        while self.next_sp < len(self.sps) and pc.setpoints.level() < self.lookahead:
            self.entry[...] = self.sps[self.next_sp]
            pc.setpoints.push(self.entry)
            self.next_sp += 1
        f = self.core.feedback
        self.cycle.step_into(f["l_m"], f["l_dot_mps"], self.model, self.core.tick)
        pc.dynamics.write(self.model)
        super().tick(t_ns, lateness_ns)


def ride(gap_ms: float, at_s: float | None = 0.5, watchdog_s: float | None = None,
         move_s: float = 1.0, z_m: float = 0.010, after_s: float = 0.1,
         stolen_ms: float = 0.0, in_tick: int = 0, one_call: bool = False) -> dict:
    """A ``move_s`` min-jerk move of ``z_m`` up, RUNNING on the sim board in real time, with
    one host gap of ``gap_ms`` at ``at_s`` into the move (None: while IDLE, before ARM), of
    which ``stolen_ms`` the host is seen to have stolen (steal time); ``in_tick``: the gap
    after the wake-up (GapClock); ``one_call``: the ticks from 100 before the gap to
    ``after_s`` past it served by one ``serve`` call, as the product's loop serves them (one
    call a tick starts a new schedule after a gap: the next wake-up is not late), and only
    the end's figures returned (state, faults, pauses, skipped).

    Returns: ``state``, ``faults`` at the end; ``drift_m``, how far the true pose moved
    (translation) during the gap; ``error_m``, the largest |l - l_d| of a leg from the gap to
    ``after_s`` past it; ``du_n``, the largest force change a tick over the same ticks, and
    ``track_du_n`` that of the 100 ticks before the gap; ``idle_rearms``; ``board_faults`` (the board's sticky bits);
    ``host_pauses``, ``paused_ns``; ``skipped``: setpoints dropped for missed deadlines;
    ``lateness_ns``, ``host_paused_ns``: the telemetry's of the tick that woke after it."""
    over = [f'dpram.instance="t-gap-{os.getpid()}"']
    if watchdog_s is not None:
        over.append(f"hal.watchdog.timeout_s={watchdog_s}")
    config = load_config(overrides=over)
    n = round(move_s * 1e9 / PERIOD_NS) + 1
    pose, rate, acc = min_jerk(n, PERIOD_NS * 1e-9, np.array([0, 0, z_m, 0, 0, 0]))
    pose += config.hal.homing.reference_pose
    idle_ticks, arm_ticks = 20, 30
    # Stamped for the ticks that track them: the RUN is taken at tick idle + arm.
    sps = setpoints(config, pose, rate, acc, idle_ticks + arm_ticks)
    if at_s is None:
        at = idle_ticks // 2
    else:
        at = idle_ticks + arm_ticks + round(at_s * 1e9 / PERIOD_NS)
    clock = GapClock(at, round(gap_ms * 1e6), round(stolen_ms * 1e6), in_tick)
    board = create_board(config, "sim", timing="realtime")
    dsp = Dpram.create(config.dpram, Side.DSP)
    pc = Dpram.attach(config.dpram, Side.PC)
    try:
        board.configure(0)
        loop = FedLoop(config, board, dsp, pc, sps, clock)
        board.activate()
        pc.beat(0)
        loop.serve(idle_ticks)
        pc.post_command(Command.ARM)
        loop.serve(arm_ticks)
        pc.post_command(Command.RUN)
        before = board.truth_pose_m_rad.copy()
        served = idle_ticks + arm_ticks
        while served < at - 101:
            loop.serve(1)
            served += 1
            before[:] = board.truth_pose_m_rad
        if one_call:
            loop.serve(101 + round(after_s * 1e9 / PERIOD_NS))
            return {"state": loop.core.state, "faults": loop.core.faults,
                    "host_pauses": loop.host_pauses, "paused_ns": loop.paused_ns,
                    "skipped": loop.core.setpoints_skipped}
        u_before = loop.core.force_n.copy()
        track_du = 0.0                          # the tracking's own, the last 100 ticks
        for _ in range(100):
            loop.serve(1)
            track_du = max(track_du, float(np.abs(loop.core.force_n - u_before).max()))
            u_before[:] = loop.core.force_n
            before[:] = board.truth_pose_m_rad
        loop.serve(1)                           # the tick that wakes after the gap
        woke = loop.core.telemetry["status"].copy()
        drift = float(np.linalg.norm(board.truth_pose_m_rad[:3] - before[:3]))
        error = du = 0.0
        for _ in range(round(after_s * 1e9 / PERIOD_NS)):
            error = max(error, float(np.abs(loop.core.feedback["e_m"]).max()))
            du = max(du, float(np.abs(loop.core.force_n - u_before).max()))
            u_before[:] = loop.core.force_n
            loop.serve(1)
        return {"state": loop.core.state, "faults": loop.core.faults, "drift_m": drift,
                "error_m": error, "du_n": du, "track_du_n": track_du, "idle_rearms": loop.core.supervisor.idle_rearms,
                "board_faults": board.faults, "host_pauses": loop.host_pauses,
                "paused_ns": loop.paused_ns, "skipped": loop.core.setpoints_skipped,
                "lateness_ns": int(woke["lateness_ns"]),
                "host_paused_ns": int(woke["host_paused_ns"])}
    finally:
        board.close()
        pc.close()
        dsp.close()


def main() -> None:
    from shared.servo_states import ServoState, fault_names

    print("gap at 0.5 s into ptp:z=10mm,T=1 (18.75 mm/s), watchdog 1 s (never bites here)")
    for gap in (1, 5, 10, 20, 40, 60, 100):
        r = ride(gap, watchdog_s=1.0)
        print(f"gap {gap:4d} ms: moved {r['drift_m'] * 1e3:6.3f} mm during it, largest leg "
              f"error after {r['error_m'] * 1e3:6.3f} mm, {ServoState(r['state']).name} "
              f"{', '.join(fault_names(r['faults']))}")


if __name__ == "__main__":
    main()
