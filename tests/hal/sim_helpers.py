"""Helpers of the HAL tests: drive a board for n cycles, hold it with a leg PD on the plant's
own static forces."""

from __future__ import annotations

import numpy as np

from hal import Command
from shared.config import load_config

PERIOD_NS = 1_000_000


def sim_config(*overrides: str):
    """The default configuration with ``--set``-style overrides."""
    return load_config(None, list(overrides))


def injector(board):
    """The fault injector of a configured sim board (the one place that names the attribute)."""
    return board.port.inject


def run(board, command_of, t_ns: int, n: int, period_ns: int = PERIOD_NS):
    """n servo cycles from t_ns; ``command_of(feedback) -> Command``; returns (fb, t_ns)."""
    fb = None
    for _ in range(n):
        fb = board.read(t_ns, period_ns)
        board.write(t_ns, period_ns, command_of(fb))
        t_ns += period_ns
    return fb, t_ns


def hold_command(board, lengths_m, kp=2e5, kd=None):
    """A leg PD around ``lengths_m`` plus the true static forces (see static_forces)."""
    ff = static_forces(board)
    cmd = Command()
    cmd.enable = True
    prev = {"l": None}

    def command_of(fb):
        l = fb.leg_length_m
        rate = np.zeros(6) if prev["l"] is None else (l - prev["l"]) / (fb.period_ns * 1e-9)
        prev["l"] = l.copy()
        d = 2 * np.sqrt(kp * 25.0) if kd is None else kd
        cmd.force_n[:] = ff - kp * (l - lengths_m) - d * rate
        return cmd

    return command_of


def static_forces(board) -> np.ndarray:
    """Slide forces that hold the plant at rest where it is, from the plant's own forward
    dynamics (acceleration is affine in the forces without dry friction, which is switched
    off meanwhile): solve B f = -a0 for the platform's six accelerations."""
    import mujoco
    plant = board.port.plant
    m, d = plant.model, plant.data
    saved = d.qpos.copy(), d.qvel.copy()
    friction = m.dof_frictionloss.copy()
    m.dof_frictionloss[:] = 0.0
    free = plant.pm.free_dof
    d.qvel[:] = 0.0
    d.ctrl[:] = 0.0
    mujoco.mj_forward(m, d)
    a0 = d.qacc[free:free + 6].copy()
    b = np.empty((6, 6))
    for j in range(6):
        d.ctrl[:] = 0.0
        d.ctrl[j] = 1.0
        mujoco.mj_forward(m, d)
        b[:, j] = d.qacc[free:free + 6] - a0
    d.qpos[:], d.qvel[:] = saved
    m.dof_frictionloss[:] = friction
    d.ctrl[:] = 0.0
    mujoco.mj_forward(m, d)
    return np.linalg.solve(b, -a0)
