"""The servo against the simulated board in lock-step: a tiny PC (min-jerk setpoints, the
dynamics model of the measured state delayed by a few ticks) and the board, one process.

``run(config, ...)`` returns the TELEMETRY records of every tick (an array): the golden trace
and the closed-loop tests read them.
"""

from __future__ import annotations

import numpy as np

from dsp_node import ServoCore
from hal import Command as BoardCommand
from hal import create_board
from shared.clock import VirtualClock
from shared.dpram import Command, pack_command
from shared.dynamics import PcCycle
from shared.kinematics import Kinematics
from shared.records import SETPOINT, TELEMETRY


def min_jerk(n: int, period_s: float, target: np.ndarray) -> tuple[np.ndarray, ...]:
    """Pose, rate and acceleration (n, 6) of a rest-to-rest min-jerk move from 0 to target."""
    duration = (n - 1) * period_s
    tau = np.linspace(0.0, 1.0, n)[:, None]
    shape = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    rate = (30 * tau**2 - 60 * tau**3 + 30 * tau**4) / duration
    acc = (60 * tau - 180 * tau**2 + 120 * tau**3) / duration**2
    return shape * target, rate * target, acc * target


def setpoints(config, pose, rate, acc, first_tick: int) -> np.ndarray:
    """SETPOINT records (n,) of a pose trajectory, ticks from ``first_tick``."""
    l, ld, ldd = Kinematics(config.geometry).leg_motion(pose, rate, acc)
    out = np.zeros(len(l), SETPOINT)
    out["tick"] = first_tick + np.arange(len(l))
    out["l_d_m"], out["l_dot_d_mps"], out["l_dd_d_mps2"] = l, ld, ldd
    return out


def run(config, n_ticks: int = 400, move_ticks: int = 250, arm_at: int = 2, run_at: int = 20,
        delay_ticks: int = 3, target=(0.0, 0.0, 0.02, 0.0, 0.0, 0.03), pc_alive=None,
        events=None, core=None, trajectory=None) -> np.ndarray:
    """Ticks served, telemetry (n_ticks,). ``pc_alive(tick) -> bool`` (default: always);
    ``events``: {tick: command} more commands; ``core``: a ServoCore to drive (default new);
    ``trajectory``: (pose, rate, acc) (n, 6) from rest at the neutral pose instead of the
    min-jerk move to ``target`` in ``move_ticks``."""
    period_ns = config.dsp.period_ns
    board = create_board(config, timing="lockstep")
    clock = VirtualClock()
    core = core or ServoCore(config)
    pc = PcCycle(config.machine, config.kinematics)
    pose, rate, acc = trajectory or min_jerk(move_ticks, period_ns * 1e-9,
                                             np.asarray(target, float))
    sps = setpoints(config, pose, rate, acc, run_at)
    commands = {arm_at: Command.ARM, run_at: Command.RUN, **(events or {})}
    models, word, serial, next_sp = {}, 0, 0, 0
    trace = np.zeros(n_ticks, TELEMETRY)
    cmd = BoardCommand()
    dyn = PcCycle.new_record()
    try:
        board.configure(clock.now_ns())
        board.activate()
        for tick in range(n_ticks):
            t = clock.now_ns()
            fb = board.read(t, period_ns)
            if tick in commands:
                serial += 1
                word = pack_command(serial, commands[tick])
            sp = None
            if core.wants_setpoint(word) and next_sp < len(sps):
                sp = sps[next_sp]
                next_sp += 1
            model = models.pop(tick, None)
            alive = True if pc_alive is None else pc_alive(tick)
            core.step(fb.record, sp, model, word, alive, t)
            cmd.force_n, cmd.enable = core.force_n, core.enable
            status = board.write(t, period_ns, cmd)
            tel = core.telemetry
            tel["status"]["board_status"] |= status
            tel["true_l_m"] = board.truth_l_m
            tel["true_pose_m_rad"] = board.truth_pose_m_rad
            tel["truth_valid"] = board.truth_valid
            trace[tick] = tel
            if alive:                     # the PC's model of this tick, a few ticks later
                f = core.feedback
                pc.step_into(f["l_m"], f["l_dot_mps"], dyn, tick)
                dyn["compute_ns"] = 0        # wall time: not part of a deterministic trace
                models[tick + delay_ticks] = dyn.copy()
            clock.advance(period_ns)
    finally:
        board.close()
    return trace
