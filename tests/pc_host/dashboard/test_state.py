"""The dashboard's state rendered into a capture console: state, legs, faults, force flags."""

from __future__ import annotations

import io

import numpy as np
import pytest
from rich.console import Console

from pc_host.dashboard import NEAR_LIMIT, DashboardState
from shared.records import DYNAMICS
from shared.servo_states import Fault, ServoState
from tests.pc_host.dashboard.telemetry_rows import rows

STATUS = {"state": "running", "dsp_tick": 0, "pushed": 0, "last_tick": 10_005,
          "phases": {"approach": [5, 2004], "settle": [2005, 2304], "track": [2305, 9704],
                     "finish": [9705, 10_005]},
          "models": 0, "cycle_ns": {"count": 10, "p50": 16_200, "p99": 47_200, "max": 90_000}}


def _text(renderable) -> str:
    console = Console(file=io.StringIO(), width=140, record=True, color_system=None)
    console.print(renderable)
    return console.export_text()


def _leg_rows(text: str) -> dict[int, str]:
    """The legs' table lines by leg number (the line starts with the number)."""
    out = {}
    for line in text.splitlines():
        first = line.split("│")[0].strip() if "│" in line else ""
        if first.isdigit():
            out[int(first)] = line
    return out


def test_the_state_the_legs_and_the_timing_are_shown(config):
    s = DashboardState(config)
    e = np.array([1, 2, 3, 4, 5, 6]) * 1e-5                  # leg i+1: (i+1) * 10 um
    s.telemetry(rows(np.arange(3000, 4000), e_m=e, u_n=100.0,
                     lateness_ns=np.arange(1000) * 100, fifo_level=48))
    s.pc_status(STATUS, 0)
    text = _text(s.render())
    assert "RUNNING" in text and "faults: none" in text and "tick 3999" in text
    assert "phase track" in text
    assert "lateness p99 99.0 us, max 99.9 us" in text
    assert "PC cycle p50 16.2 us, p99 47.2 us" in text and "FIFO 48 (min 48); models 0" in text
    legs = _leg_rows(text)
    assert sorted(legs) == [1, 2, 3, 4, 5, 6]               # the user's numbers, not 0..5
    for n in range(1, 7):
        assert f"{n * 0.01:.4f}" in legs[n]                  # max |e| in mm


def test_a_fault_is_named_and_the_state_shown_by_name(config):
    s = DashboardState(config)
    word = int(Fault.FIFO_UNDERFLOW | Fault.MODEL_STALE)
    s.telemetry(rows(np.arange(10), state=ServoState.HOLD, faults=word))
    text = _text(s.render())
    assert "HOLD" in text and "faults: FIFO_UNDERFLOW  warnings: MODEL_STALE" in text
    assert "PC cycle -;" in text and "cycle p99 - |" in s.log_line()      # no PC status yet
    assert "HOLD" in s.log_line() and "faults FIFO_UNDERFLOW warnings MODEL_STALE" \
        in s.log_line()
    s.telemetry(rows(np.arange(10, 20), faults=int(Fault.MODEL_STALE)))  # a warning alone
    text = _text(s.render())
    assert "faults: none  warnings: MODEL_STALE" in text
    assert " faults " not in s.log_line() and "warnings MODEL_STALE" in s.log_line()


def test_a_force_near_the_limit_is_flagged_and_one_at_it_more_so(config):
    limit = config.machine.actuator.force_peak_n
    s = DashboardState(config)
    u = np.array([0.5, NEAR_LIMIT - 0.01, NEAR_LIMIT + 0.01, 0.95, 0.2, 0.99]) * limit
    request = u.copy()
    request[5] = 1.3 * limit                # the law asked beyond the limit: clipped to u
    r = rows(np.arange(100), u_n=0.1 * limit)
    r[40]["feedback"]["u_n"] = -u           # a peak of |u| one tick long, negative
    r[40]["u_request_n"] = -request
    s.telemetry(r)
    legs = _leg_rows(_text(s.render()))
    flags = [("AT LIMIT" in legs[n], "near limit" in legs[n]) for n in range(1, 7)]
    assert flags == [(False, False), (False, False), (False, True), (False, True),
                     (False, False), (True, False)]
    assert f"{0.95 * limit:.1f}" in legs[4] and "95 %" in legs[4]
    assert "3:near limit,4:near limit,6:AT LIMIT" in s.log_line()


def test_a_peak_leaves_the_window_after_a_second_of_ticks(config):
    limit = config.machine.actuator.force_peak_n
    s = DashboardState(config)
    ticks_1s = round(1e9 / config.dsp.period_ns)
    s.telemetry(rows(np.arange(0, 10), u_n=0.95 * limit))
    assert "near limit" in s.log_line()
    s.telemetry(rows(np.arange(10, 10 + ticks_1s), u_n=0.1 * limit))
    assert "near limit" not in s.log_line()


def test_missing_ticks_are_counted_and_a_new_run_restarts_the_window(config):
    s = DashboardState(config)
    s.telemetry(rows(np.r_[0:10, 15:20]))           # 5 ticks missing inside the batch
    s.telemetry(rows(np.arange(23, 30)))            # 3 missing between batches
    s.pc_status(STATUS, 4)
    assert s.missing_ticks == 8 and s.rows == 22
    assert "telemetry 22 rows, 8 ticks missing, 4 lost in the ring" in _text(s.render())
    s.telemetry(rows(np.arange(0, 5), e_m=2e-6))    # the DSP started again from tick 0
    assert s.restarts == 1 and s.missing_ticks == 8 and s.window.stats().rows == 5


def test_phase_and_progress_follow_the_pc_status(config):
    s = DashboardState(config)
    assert s.phase() is None
    s.pc_status(STATUS, 0)                          # no telemetry yet: the PC's dsp_tick
    assert s.phase() == ("before", 0.0)
    s.telemetry(rows(np.arange(6000, 6001)))
    name, progress = s.phase()
    assert name == "track" and progress == pytest.approx((6000 - 5) / 10_000)
    s.telemetry(rows(np.arange(10_100, 10_101)))
    assert s.phase() == ("after", 1.0)


@pytest.mark.parametrize("state", [ServoState.STOPPING, ServoState.IDLE, ServoState.FAULT])
def test_no_phase_is_shown_once_the_servo_stopped(config, state):
    s = DashboardState(config)
    s.pc_status(STATUS, 0)
    s.telemetry(rows(np.arange(6000, 6001), state=ServoState.HOLD))
    assert s.phase()[0] == "track"                  # held: still on the plan (resumable)
    s.telemetry(rows(np.arange(6001, 6002), state=state))
    assert s.phase() is None and "phase" not in _text(s.render())
    assert "phase" not in s.log_line()


def test_no_phase_is_shown_once_the_pc_said_the_run_ended(config):
    s = DashboardState(config)
    s.telemetry(rows(np.arange(6000, 6001)))
    s.pc_status({**STATUS, "state": "the DSP went to HOLD: FIFO_UNDERFLOW"}, 0)
    assert s.phase() is None


def test_before_any_telemetry_it_says_so(config):
    s = DashboardState(config)
    assert "waiting for telemetry" in _text(s.render())
    assert s.log_line().startswith("waiting for telemetry")
    s.set_presence(False)
    assert "emulator absent" in _text(s.render()) and s.log_line().startswith("absent")


def test_dynamics_rows_are_counted(config):
    s = DashboardState(config)
    d = np.zeros(3, DYNAMICS)
    d["valid"] = [1, 0, 1]
    s.dynamics(d)
    s.dynamics(d[0])                                # one 0-d record
    assert (s.models, s.models_invalid) == (4, 1)
    assert "; models 4 (1 not valid)" in _text(s.render())


def test_telemetry_of_another_record_is_refused_by_name(config):
    with pytest.raises(TypeError, match="expected TELEMETRY rows"):
        DashboardState(config).telemetry(np.zeros(2, DYNAMICS))
