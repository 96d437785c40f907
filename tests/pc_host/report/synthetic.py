"""Synthetic runs with known answers: telemetry built from a known pose path and known errors.

``synthetic_run(config, ...)`` returns a ``Run`` (not on disk) whose setpoints are the inverse
kinematics of a smooth pose path, whose encoders read the IK of that path plus a known pose
error, whose truth is the path plus another known error, and whose sliding functions,
forces and model ages are set to known values. The tests compute the expected figures by
hand from those values.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pc_host.runlog import Run
from shared.kinematics import Kinematics
from shared.records import DYNAMICS, TELEMETRY
from shared.servo_states import ServoState

N_APPROACH = 100
TRACK_TICKS = 900


def pose_path(n: int, period_s: float = 1e-3) -> tuple[np.ndarray, ...]:
    """A smooth path (n, 6): pose, rate, acceleration, m and rad (0.5 Hz, a few mm / mrad)."""
    t = np.arange(n)[:, None] * period_s
    w = 2 * np.pi * 0.5
    amp = np.array([0.004, -0.003, 0.002, 0.002, -0.003, 0.004])
    return amp * np.sin(w * t), amp * w * np.cos(w * t), -amp * w * w * np.sin(w * t)


def synthetic_run(config, pose_error_enc=None, pose_error_true=None, s_mps=None,
                  u_n=None, age_ticks: int = 2, n: int = N_APPROACH + TRACK_TICKS,
                  meta: dict | None = None) -> Run:
    """A run of ``n`` ticks: approach ticks 0..99, track 100..n-1 (run.json phases).

    ``pose_error_enc`` / ``pose_error_true`` (n, 6): pose errors of the encoders' FK and of
    the truth (default zero); ``s_mps`` (n, 6), ``u_n`` (n, 6) (default zero); every tick
    RUNNING with the model of ``age_ticks`` before (the start model, -1, before tick
    ``age_ticks``)."""
    kin = Kinematics(config.geometry)
    zero = np.zeros((n, 6))
    e_enc = zero if pose_error_enc is None else pose_error_enc
    e_true = zero if pose_error_true is None else pose_error_true
    pose, rate, acc = pose_path(n)
    l_d, ld_d, ldd_d = kin.leg_motion(pose, rate, acc)
    l_m, ld_m, _ = kin.leg_motion(pose + e_enc, rate, acc)
    tel = np.zeros(n, TELEMETRY)
    fb, st, sp = tel["feedback"], tel["status"], tel["setpoint"]
    ticks = np.arange(n)
    fb["tick"], fb["t_ns"] = ticks, ticks * config.dsp.period_ns
    fb["l_m"], fb["l_dot_mps"], fb["e_m"] = l_m, ld_m, l_m - l_d
    fb["s_mps"] = zero if s_mps is None else s_mps
    fb["u_n"] = zero if u_n is None else u_n
    fb["state"] = ServoState.RUNNING
    sp["tick"], sp["l_d_m"], sp["l_dot_d_mps"], sp["l_dd_d_mps2"] = ticks, l_d, ld_d, ldd_d
    st["model_tick"] = np.where(ticks >= age_ticks, ticks - age_ticks, -1)
    st["model_age_ticks"] = ticks - st["model_tick"]
    st["setpoint_tick"] = ticks
    tel["true_pose_m_rad"] = pose + e_true
    tel["true_l_m"] = kin.leg_lengths(pose + e_true)
    tel["truth_valid"] = 1
    base = {"trajectory": "synthetic", "mode": "lockstep", "plant": "default",
            "phases": {"approach": [0, N_APPROACH - 1], "track": [N_APPROACH, n - 1]},
            "period_ns": config.dsp.period_ns, "outcome": "done", "exit_code": 0}
    return Run(folder=Path("."), telemetry=tel, dynamics=np.zeros(0, DYNAMICS),
               meta={**base, **(meta or {})}, config=config)

