"""scripts/fault_suite.py: its figures from a known telemetry trace (exactly), and each
real-time scenario of the fault suite run on real processes, its outcome asserted (state, the
fault named, exit codes, nothing left in /dev/shm or the process table; never its timing
beyond bounds of the configuration). The rig is the script's own (``live``, ``second_dsp``,
``segments``): one rig for the figures of docs/faults.md and for these tests."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import numpy as np
import pytest

from shared.config import load_config
from shared.dpram import SHM_DIR
from shared.records import TELEMETRY
from shared.servo_states import Fault, ServoState
from tests.scripts.conftest import script_module

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "fault_suite.py"
# A DSP's start and a run of TRAJECTORY, the act, the stop and the DSP's own end on a lost PC
# (heartbeat, stop, orphan timeout), twice over for a loaded machine.
TIMEOUT_S = 900
TRAJECTORY = "ptp:x=20mm,T=3"          # long enough for the act at 1 s and its aftermath
AT_S = 1.0
CFG = load_config(None, [])


@pytest.fixture(scope="module")
def fs():
    with script_module(SCRIPT) as module:
        yield module


def _args(*sets: str) -> argparse.Namespace:
    return argparse.Namespace(trajectory=TRAJECTORY, at_s=AT_S, set=list(sets), attempts=3)


# ---- the figures, from a trace whose answers are known ------------------------------------------

def _trace() -> tuple[np.ndarray, int]:
    """1 s of ticks at 1 ms, the act at 500 ms: a new FIFO_UNDERFLOW at 550 (MODEL_STALE
    latched since 100), HOLD at 600, FAULT (drives off) at 700; forces rising 1 N a tick with
    one 50 N step at 620 and 0 from the FAULT on; the truth 0.1 mm off its setpoint, 0.5 mm at
    650; the platform 2 mm away at 800, after the drives went off."""
    n, t0 = 1000, 500_000_000
    r = np.zeros(n, TELEMETRY)
    fb = r["feedback"]
    fb["t_ns"] = np.arange(n) * 1_000_000
    fb["tick"] = np.arange(n)
    fb["state"] = ServoState.RUNNING
    fb["state"][600:700] = ServoState.HOLD
    fb["state"][700:] = ServoState.FAULT
    fb["faults"][100:] = int(Fault.MODEL_STALE)
    fb["faults"][550:] |= int(Fault.FIFO_UNDERFLOW)
    u = np.arange(n, dtype=float)
    u[620:] += 50.0
    u[700:] = 0.0
    fb["u_n"] = u[:, None]
    r["setpoint"]["l_dot_d_mps"][499] = 0.12
    r["status"]["setpoint_tick"] = np.arange(n)
    r["truth_valid"] = 1
    r["true_l_m"] = 1e-4
    r["true_l_m"][650, 3] = 5e-4
    r["true_pose_m_rad"][800:, 0] = 2e-3
    return r, t0


def test_the_figures_of_a_known_trace_are_its_own(fs):
    rows, t0 = _trace()
    row = fs.Row("known")
    fs.figures(row, rows, t0)
    assert row.speed_mps == pytest.approx(0.12)
    assert row.detect_ms == 50.0 and row.detected == "FIFO_UNDERFLOW"   # new bits only
    assert row.latched == "MODEL_STALE"                                # the ones before
    assert row.hold_ms == 100.0 and row.off_ms == 200.0
    assert row.du_n == 51.0 and row.du_at_ms == 120.0     # the drives' off step not counted
    assert row.track_du_n == 1.0
    assert row.dev_mm == pytest.approx(0.5) and row.track_dev_mm == pytest.approx(0.1)
    assert row.drift_mm == pytest.approx(2.0)
    assert [s[:2] for s in row.states] == [(50.0, "RUNNING"), (100.0, "HOLD"), (200.0, "FAULT")]


def test_the_stop_ramps_figures_of_a_known_trace(fs):
    """A HOLD at 600 whose ramp reaches rest at 610 (the setpoint's rate 0 from there), the
    stop point 1.000 m; leg 0 moving up, 0.1 mm ahead of its setpoint at the stop, goes 0.3
    mm past the stop point (0.2 beyond its lead); leg 1, moving down, stays short of it."""
    rows, t0 = _trace()
    sp = rows["setpoint"]
    sp["l_d_m"] = 1.0
    sp["l_dot_d_mps"][:610] = [0.1, -0.1, 0, 0, 0, 0]
    rows["true_l_m"] = 1.0
    rows["true_l_m"][599, 0] = 1.0001
    rows["true_l_m"][640, 0] = 1.0003
    rows["true_l_m"][640, 1] = 1.0005            # above the stop point: short, moving down
    row = fs.Row("ramp")
    fs.figures(row, rows, t0)
    assert row.ramp_ms == 11.0                   # from the last tracked tick, 599, to 610
    assert row.past_mm == pytest.approx(0.2)
    row = fs.Row("running")
    rows["feedback"]["state"][600:700] = ServoState.RUNNING      # no stop: no ramp figures
    fs.figures(row, rows, t0)
    assert row.ramp_ms is None and row.past_mm is None


def test_a_window_bounds_the_figures_to_the_act(fs):
    rows, t0 = _trace()
    row = fs.Row("window")
    fs.figures(row, rows, t0, window_ns=110_000_000)        # up to 610 ms: before the step
    assert row.detect_ms == 50.0 and row.hold_ms == 100.0
    assert row.off_ms is None and row.drift_mm is None
    assert row.du_n == 1.0 and row.dev_mm == pytest.approx(0.1)


def test_a_dsp_dead_at_the_act_leaves_its_figures_empty_not_an_error(fs):
    rows, t0 = _trace()
    row = fs.Row("dead")
    fs.figures(row, rows[:400], t0)
    assert row.speed_mps == 0.0 and row.detect_ms is None and row.off_ms is None
    assert "no tick after the act" in row.note


# ---- the scenarios, on real processes --------------------------------------------------------

def _nothing_left(row) -> None:
    assert row.ran, row.note
    assert not row.traceback, row.said
    assert not row.alive, row
    assert not [n for n in os.listdir(SHM_DIR) if f"-{row.scenario}" in n and "fsuite" in n]


def _ran_on(fs, row, stall_s: float) -> None:
    """The run went on past the act's own window (the stall and fs.WINDOW_S): it completed
    (exit 0), or it ended later on what a loaded VM does to a run (its ~100 ms losses: a
    FOLLOWING_ERROR, a fourth HOLD), not on the act."""
    window_ms = 1e3 * (stall_s + fs.WINDOW_S)
    assert row.pc_rc == 0 or (row.pc_rc == 1 and row.pc_end_ms > window_ms), row
    assert row.dsp_rc == 0, row                 # spm dsp served on: stopped by the script


@pytest.mark.slow
@pytest.mark.timeout(TIMEOUT_S)
@pytest.mark.parametrize("name", ["pc-stall-50", "pc-stall-200"])
def test_a_pc_stalled_mid_track_rides_through_or_holds_and_resumes(fs, tmp_path, name):
    """Shorter than the heartbeat timeout: the DSP rides through or holds (the model's age,
    the FIFO) and the PC resumes; never FAULT, STOPPING or PC_LOST in the act's window; both
    processes' ends clean."""
    row = fs.attempts(name, _args("host.max_resumes=20"), tmp_path)
    _nothing_left(row)
    for _, state, faults in row.states:
        assert state not in ("FAULT", "STOPPING") and "PC_LOST" not in faults, row
    _ran_on(fs, row, fs.STALLS[name][1])
    assert row.left == []


@pytest.mark.slow
@pytest.mark.timeout(TIMEOUT_S)
def test_a_pc_stalled_1000_ms_is_held_at_the_model_age_limit_and_never_faults(fs, tmp_path):
    """As long as the heartbeat timeout: HOLD (the ramped stop) once the model is older than
    its limit, PC_LOST latched if the beat came back late; never FAULT (drives cut). Then the
    PC resumes (exit 0) or, if it came back after pc_lost_stop_s, a controlled stop naming
    PC_LOST (exit 1); both processes end, nothing left."""
    row = fs.attempts("pc-stall-1000", _args("host.max_resumes=20"), tmp_path)
    _nothing_left(row)
    assert row.hold_ms is not None, row
    assert row.hold_ms <= 1e3 * (CFG.supervisor.model_max_age_s + 0.1), row
    assert all(state != "FAULT" for _, state, _ in row.states), row
    if row.pc_rc == 1 and "PC_LOST" in row.outcome:
        assert any(state == "STOPPING" for _, state, _ in row.states), row     # controlled
    else:
        _ran_on(fs, row, 1.0)
    assert row.left == []


@pytest.mark.slow
@pytest.mark.timeout(TIMEOUT_S)
def test_a_dsp_stalled_20_ms_is_an_overrun_warning_and_the_servo_rides_through(fs, tmp_path):
    """Below the board's watchdog: OVERRUN latched (a warning) at the first tick after it, the
    servo goes on. The watchdog as long as the heartbeat timeout, as in fault_suite's other
    rows: a loaded VM's own losses of ~100 ms are not this test's."""
    for _ in range(3):      # a run whose OVERRUN the loaded VM latched before the act: again
        row = fs.attempts("dsp-stall-20", _args(*fs.WIDE_WATCHDOG, "host.max_resumes=20"),
                          tmp_path)
        if "OVERRUN" not in row.latched.split(","):
            break
    _nothing_left(row)
    assert "OVERRUN" in row.detected, row
    assert all(state == "RUNNING" for _, state, _ in row.states[:1]), row   # rode through
    _ran_on(fs, row, 0.02)
    assert row.left == [], row


@pytest.mark.slow
@pytest.mark.timeout(TIMEOUT_S)
@pytest.mark.parametrize("name", ["dsp-stall-60", "dsp-stall-200"])
def test_a_dsp_stalled_past_the_watchdog_cuts_the_drives_and_the_pc_says_why(fs, tmp_path,
                                                                            name):
    """Past the board's 50 ms watchdog: BOARD_WATCHDOG at the first tick after the stall,
    FAULT (drives off) at that tick; spm pc exits 1 naming it."""
    row = fs.attempts(name, _args(), tmp_path)
    _nothing_left(row)
    assert "BOARD_WATCHDOG" in row.detected, row
    assert row.off_ms is not None and row.off_ms <= row.detect_ms + 1.0, row
    assert row.pc_rc == 1 and "BOARD_WATCHDOG" in row.outcome, row
    assert row.left == []


@pytest.mark.slow
@pytest.mark.timeout(TIMEOUT_S)
def test_a_killed_pc_makes_spm_dsp_stop_by_itself_exit_1_and_remove_its_segment(fs, tmp_path):
    row = fs.attempts("pc-killed", _args(), tmp_path)
    _nothing_left(row)
    assert any("PC_LOST" in faults for _, _, faults in row.states), row
    bound_ms = 1e3 * (CFG.dpram.heartbeat_timeout_s + CFG.supervisor.pc_lost_stop_s
                      + CFG.supervisor.stop_timeout_s + 1.0)
    assert row.off_ms is not None and row.off_ms <= bound_ms, row
    assert row.dsp_rc == 1 and row.dsp_end_ms is not None, row   # by itself, not our SIGINT
    assert row.left == []


@pytest.mark.slow
@pytest.mark.timeout(TIMEOUT_S)
def test_a_killed_dsp_makes_spm_pc_exit_1_saying_so(fs, tmp_path):
    """The PC ends within its bound on a DSP that stopped beating, exit 1; what the killed
    DSP could not remove (its segment, doorbell, lock) is left for the next start."""
    row = fs.attempts("dsp-killed", _args(), tmp_path)
    _nothing_left(row)
    assert row.pc_rc == 1 and "the DSP stopped" in row.outcome, row
    assert row.pc_end_ms <= 1e3 * (CFG.dpram.heartbeat_timeout_s + 10), row


@pytest.mark.slow
@pytest.mark.timeout(TIMEOUT_S)
def test_after_both_are_killed_the_next_spm_dsp_recovers_the_instance(fs, tmp_path):
    row = fs.attempts("both-killed", _args(), tmp_path)
    _nothing_left(row)
    assert any(n.endswith("both-killed") for n in row.left), row     # the killed pair's
    assert row.said.startswith("next spm dsp: ready") and "stale segment" in row.said, row


@pytest.mark.slow
@pytest.mark.timeout(TIMEOUT_S)
def test_a_second_spm_dsp_is_refused_and_the_first_serves_on(fs, tmp_path):
    row = fs.second_dsp(_args(), tmp_path)
    assert row.ran and not row.traceback, row
    assert row.dsp_rc == 1 and "a second one is refused" in row.said, row
    assert "served on, exit 0" in row.note and row.left == [], row


@pytest.mark.timeout(TIMEOUT_S)
def test_segments_that_may_not_be_used_are_refused_by_both_commands(fs, tmp_path):
    """spm pc exits 2 on each, spm dsp 1 and leaves what is not its own; a stale one spm dsp
    removes and serves on (stopped by the script's SIGINT: 0)."""
    rows = {r.scenario: r for r in fs.segments(_args(), tmp_path)}
    kinds = ["stale", "corrupt", "other-version"] + (["foreign-owned"] if os.geteuid() == 0
                                                      else [])
    assert len(rows) == 2 * len(kinds)
    for kind in kinds:
        pc, dsp = rows[f"segment {kind}, spm pc"], rows[f"segment {kind}, spm dsp"]
        for r in (pc, dsp):
            assert r.ran and not r.traceback, r
        assert pc.pc_rc == 2 and "refused" in pc.said, pc
        if kind == "stale":
            assert dsp.dsp_rc == 0 and "stale segment" in dsp.said and dsp.left == [], dsp
        else:
            assert dsp.dsp_rc == 1 and "not replaced" in dsp.said, dsp
            assert any(n.endswith(kind) for n in dsp.left), dsp      # never removed
    left = [n for n in os.listdir(SHM_DIR) if f"fsuite-{os.getpid()}" in n]
    assert left == []                                    # the script's own clean-up
