"""The PC's shell against a fake DSP (tests/pc_host/host/fake_dsp.py): feeding, model
cycle, refusals, reactions to HOLD and FAULT."""

from __future__ import annotations

import os
import time

import numpy as np
import pytest

from pc_host.host import START_LEAD_TICKS, Infeasible, PcHost
from pc_host.trajectory import load_trajectory
from shared.config import load_config
from shared.dpram import Command
from shared.dynamics import DynamicsModel
from shared.servo_states import Fault, ServoState
from tests.pc_host.host.fake_dsp import FakeDsp
from tests.pc_host.model_checks import assert_model_of_feedback

START = np.array([0.003, -0.002, 0.001, 0.0, 0.01, -0.01])


def _config(name: str, *extra: str):
    return load_config(None, [f"dpram.instance='pct-{name}-{os.getpid()}'",
                              "host.settle_s=0.05", *extra])


def test_a_short_run_feeds_ik_and_answers_with_the_model_of_each_feedback(kin):
    config = _config("run")
    with FakeDsp(config, start_pose=START) as dsp:
        host = PcHost(config, load_trajectory("ptp:x=5mm,T=0.3"))
        report = host.run()
    assert dsp.error is None
    assert report.exit_code == 0 and report.outcome == "done", report
    assert dsp.commands == [Command.ARM, Command.RUN, Command.STOP]
    # Setpoints: IK of the plan at their ticks, every tick of the plan, in order.
    popped = np.array(dsp.popped)
    ticks = popped["tick"]
    assert np.array_equal(np.diff(ticks), np.ones(ticks.size - 1))
    assert ticks.size >= report.pushed - 2 * host.config.host.lookahead_s * 1000
    tick0 = ticks[0]
    start = report.phases["approach"][0]
    assert start >= START_LEAD_TICKS and 0 <= tick0 - start <= 10   # few skipped, if any
    s = host.plan.sample((ticks - start) * (config.dsp.period_ns * 1e-9))  # as fed
    l, ld, ldd = kin.leg_motion(s.pose, s.pose_rate, s.pose_acc)
    assert np.array_equal(popped["l_d_m"], l) and np.array_equal(popped["l_dd_d_mps2"], ldd)
    # The plan starts at the platform's present pose (FK of the feedback): no step.
    assert np.abs(host.plan.sample(0.0).pose[0] - START).max() < 1e-9
    # The dynamics mailbox: the model at the FK pose of the feedback it is stamped with.
    model = DynamicsModel(config.machine)
    models = [m for m in dsp.models if m["valid"]]
    assert len(models) > 0.5 * ticks.size
    for m in models[:: max(1, len(models) // 40)]:
        fb = dsp.feedback[int(m["tick"])]
        assert_model_of_feedback(kin, model, m, fb)
    assert report.cycle_ns["count"] == report.models > 0
    assert report.telemetry_read > 0 and report.model_age_ticks["count"] > 0


def test_an_infeasible_trajectory_is_refused_before_anything_moves():
    config = _config("infeasible")
    with FakeDsp(config) as dsp:
        host = PcHost(config, load_trajectory("ptp:x=150mm,T=0.2"))
        with pytest.raises(Infeasible) as info:
            host.run()
    assert not info.value.report.feasible
    assert dsp.commands == [] and dsp.popped == []
    assert dsp.dp.setpoints.level() == 0


@pytest.mark.parametrize("go_to", [ServoState.FAULT, ServoState.HOLD])
def test_hold_or_fault_ends_the_run_non_zero_naming_the_fault(go_to):
    config = _config(f"fault{go_to.value}", "host.max_resumes=0")
    word = int(Fault.ENCODER | Fault.STROKE_LIMIT)
    with FakeDsp(config, fault_at_run_tick=100, fault_word=word, go_to=go_to) as dsp:
        report = PcHost(config, load_trajectory("ptp:x=5mm,T=1")).run()
    assert report.exit_code == 1
    assert go_to.name in report.outcome and "ENCODER" in report.outcome
    assert report.faults == ["ENCODER", "STROKE_LIMIT"]
    # Stopped feeding: the FIFO holds the look-ahead and the ticks the PC took to see the
    # state (2 allowed were 5 at load 4), below its capacity; a PC that went on would fill
    # it, the fake DSP popping nothing from the fault on.
    left = report.pushed - len(dsp.popped)
    assert left < config.dpram.fifo_capacity, (left, report.pushed)
    # HOLD: brought to rest (STOP); FAULT: the amplifiers are off already.
    assert (Command.STOP in dsp.commands) == (go_to is ServoState.HOLD)


def test_a_stop_request_brings_the_platform_to_rest():
    config = _config("stop")
    with FakeDsp(config) as dsp:
        host = PcHost(config, load_trajectory("ptp:x=5mm,T=5"))
        host.log = lambda msg: host.request_stop()    # asked to stop as soon as it runs
        report = host.run()
    assert report.exit_code == 0 and report.outcome == "stopped on request"
    assert dsp.commands == [Command.ARM, Command.RUN, Command.STOP]
    assert report.state == "IDLE"


def test_a_dsp_that_stops_beating_ends_the_run_non_zero():
    config = _config("hung", "dpram.heartbeat_timeout_s=0.2")
    with FakeDsp(config, freeze_at_run_tick=50) as dsp:
        report = PcHost(config, load_trajectory("ptp:x=5mm,T=2")).run()
    assert dsp.error is None
    assert report.exit_code == 1 and "no heartbeat" in report.outcome
    assert report.pushed < 500


def test_a_dsp_that_stops_ticking_with_its_heartbeat_fresh_ends_the_run_non_zero():
    """The PC's own bound: no new feedback for [dpram] heartbeat_timeout_s + 0.1 s while the
    DSP's heartbeat goes on (a hung loop; or a heartbeat check that ignores its age) ends the
    run, named, exit 1, instead of waiting for ever."""
    config = _config("silent", "dpram.heartbeat_timeout_s=0.2")
    with FakeDsp(config, freeze_at_run_tick=50, beat_while_frozen=True) as dsp:
        report = PcHost(config, load_trajectory("ptp:x=5mm,T=2")).run()
    assert dsp.error is None
    assert report.exit_code == 1, report
    assert report.outcome.startswith("the DSP stopped ticking: no feedback after tick "), report
    assert "[dpram] heartbeat_timeout_s + 0.1 s = 0.3 s" in report.outcome
    assert "stop: DSP: acknowledge STOP" in report.outcome    # tried, bounded, named
    assert report.pushed < 500


def test_a_dsp_that_stops_by_itself_ends_the_run_non_zero():
    config = _config("idle")
    with FakeDsp(config, fault_at_run_tick=100, go_to=ServoState.IDLE) as dsp:
        report = PcHost(config, load_trajectory("ptp:x=5mm,T=1")).run()
    assert report.exit_code == 1 and "the DSP went to IDLE" in report.outcome
    assert Command.STOP not in dsp.commands      # nothing to stop: its amplifiers are off


def test_a_pc_stall_while_it_resumes_a_hold_is_reported(kin):
    """The PC stopped 60 ms while it waits for the held platform to come to rest (a SIGSTOP
    then, as one of the 200 ms ones measured): listed in the report's stalls like any other."""
    config = _config("stall-hold")
    pause_s = 3 * 0.02                   # three times the stall threshold (_STALL_S)
    with FakeDsp(config, start_pose=START, fault_at_run_tick=300, go_to=ServoState.HOLD,
                 fault_word=int(Fault.FIFO_UNDERFLOW)) as dsp:
        host = PcHost(config, load_trajectory("ptp:x=5mm,T=0.6"))
        held_wakes, paused = [], []

        def wait(timeout_ns: int) -> bool:
            # The third wake in HOLD is the resume's (the loop's own is the first or second).
            if host.dpram.peer_state() == ServoState.HOLD:
                held_wakes.append(1)
                if len(held_wakes) == 3:
                    paused.append(1)
                    time.sleep(pause_s)
            return host.dpram.bell.wait(timeout_ns)
        host._bell_wait = wait
        report = host.run()
    assert dsp.error is None and paused
    assert report.exit_code == 0 and len(report.resumes) == 1, report
    # The pause itself: ended inside the resume, HOLD seen -> RUN taken (this VM's own ~100 ms
    # losses are listed too, elsewhere in the run).
    (r,) = report.resumes
    assert any(s["gap_s"] >= pause_s and r["at_s"] <= s["at_s"] <= r["at_s"] + r["held_s"]
               for s in report.stalls), (report.stalls, r)


def _steps(popped: np.ndarray) -> tuple[float, float]:
    """Largest change of l_d and of l_dot_d from one popped setpoint to the next (m, m/s)."""
    return (float(np.abs(np.diff(popped["l_d_m"], axis=0)).max()),
            float(np.abs(np.diff(popped["l_dot_d_mps"], axis=0)).max()))


def test_a_hold_is_resumed_from_where_the_platform_stands_and_the_run_completes(kin):
    config = _config("resume")
    offset = 0.5e-3      # the hold ends 0.5 mm from the last setpoint: not where it was fed
    traj = load_trajectory("ptp:x=5mm,T=0.6")
    with FakeDsp(config, start_pose=START, fault_at_run_tick=300, go_to=ServoState.HOLD,
                 fault_word=int(Fault.FIFO_UNDERFLOW), hold_offset_m=offset) as dsp:
        host = PcHost(config, traj)
        report = host.run()
    assert dsp.error is None
    assert report.exit_code == 0 and report.outcome.startswith("done (resumed from 1 HOLD")
    assert dsp.commands == [Command.ARM, Command.RUN, Command.RUN, Command.STOP]
    (resume,) = report.resumes
    assert resume["cause"] == ["FIFO_UNDERFLOW"] and resume["withdrawn"] > 0
    assert resume["held_s"] > 0 and resume["plan_s"] > 0
    popped, k = np.array(dsp.popped), dsp.popped_at_fault[0]
    before, after = popped[:k], popped[k:]
    # Nothing withdrawn was popped: the setpoints after the hold are the new plan's, from
    # the legs where the platform stood (the last setpoint plus the offset), at rest.
    first = after[0]
    assert np.abs(first["l_d_m"] - (before[-1]["l_d_m"] + offset)).max() < 1e-6
    assert np.abs(first["l_dot_d_mps"]).max() < 1e-6
    assert first["tick"] == report.phases["rejoin"][0] + 1 or \
        report.phases["rejoin"][0] <= first["tick"] <= report.phases["rejoin"][0] + 10
    # No step anywhere in what the DSP was fed (its rejoin is a quintic at its limits' share).
    for part in (before, after):
        dl, dv = _steps(part)
        assert dl < 1e-4 and dv < 0.05, (dl, dv)
    # And the plan's remainder was fed to its end: the final setpoint is the plan's last.
    end = host.plan.sample(host.plan.duration_s)
    l_end = kin.leg_motion(end.pose, end.pose_rate, end.pose_acc)[0][0]
    assert np.abs(popped[-1]["l_d_m"] - l_end).max() < 1e-9


def test_a_rejoin_the_dsp_refuses_for_starting_mid_move_is_planned_again(kin, monkeypatch):
    """The PC lost its CPU between its reading of the DSP's tick and its RUN: the DSP would
    start in the middle of the rejoin and refuses it (START_SPEED, the FIFO emptied); the PC
    plans the rejoin again from a fresh reading and the run completes."""
    from shared.dpram import Dpram, Refusal
    from shared.errors import OperationError

    config = _config("refused-rejoin")
    with FakeDsp(config, start_pose=START, fault_at_run_tick=300, go_to=ServoState.HOLD,
                 fault_word=int(Fault.FIFO_UNDERFLOW)) as dsp:
        host = PcHost(config, load_trajectory("ptp:x=5mm,T=0.6"))
        command, runs, lines = host.command, [], []

        def refuse_the_first_rejoin(cmd):
            if cmd == Command.RUN:
                runs.append(1)
                if len(runs) == 2:                 # the rejoin's first RUN: as the DSP would
                    host.dpram.setpoints.withdraw()
                    raise OperationError("DSP refused RUN in state HOLD: its first setpoint "
                                         "moves a leg at 27.000 mm/s")
            return command(cmd)
        monkeypatch.setattr(host, "command", refuse_the_first_rejoin)
        monkeypatch.setattr(Dpram, "peer_refusal_reason", lambda self: int(Refusal.START_SPEED))
        log = host.log
        monkeypatch.setattr(host, "log", lambda text: (lines.append(text), log(text)))
        report = host.run()
    assert dsp.error is None
    assert report.exit_code == 0 and len(report.resumes) == 1, report
    assert len(runs) == 3 and dsp.commands == [Command.ARM, Command.RUN, Command.RUN,
                                               Command.STOP]
    assert any("planning it again (2 of 3)" in line for line in lines), lines
    after = np.array(dsp.popped)[dsp.popped_at_fault[0]:]
    assert np.abs(after[0]["l_dot_d_mps"]).max() < 1e-6         # from rest


def test_holds_beyond_max_resumes_end_the_run_non_zero_after_resuming_that_many():
    config = _config("resumes", "host.max_resumes=2")
    with FakeDsp(config, fault_at_run_tick=(100, 200, 300), go_to=ServoState.HOLD,
                 fault_word=int(Fault.MODEL_TOO_OLD)) as dsp:
        report = PcHost(config, load_trajectory("ptp:x=5mm,T=2")).run()
    assert dsp.error is None
    assert report.exit_code == 1 and "HOLD" in report.outcome
    assert "max_resumes 2" in report.outcome
    assert len(report.resumes) == 2
    assert dsp.commands == [Command.ARM] + [Command.RUN] * 3 + [Command.STOP]
