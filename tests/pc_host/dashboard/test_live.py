"""The live dashboard's shell: rich.live on a terminal, log lines otherwise, drawn when due."""

from __future__ import annotations

import io
import threading

import numpy as np
import pytest
from rich.console import Console

from pc_host.dashboard import DashboardState, LiveDashboard
from shared.servo_states import ServoState
from tests.pc_host.dashboard.telemetry_rows import rows

S = 1_000_000_000


def test_not_a_terminal_gives_a_plain_log_line_every_log_s(config):
    state, out = DashboardState(config), io.StringIO()
    console = Console(file=out, width=80)
    assert not console.is_terminal
    with LiveDashboard(state, console, log_s=2.0) as dash:
        drawn = []
        for k in range(9):                          # 0, 0.5, ..., 4 s
            if k == 3:
                state.telemetry(rows(np.arange(100), state=ServoState.ARMED))
            drawn.append(dash.tick(k * S // 2))
        dash.event("emulator appeared")
    assert drawn == [True, False, False, False, True, False, False, False, True]
    lines = out.getvalue().splitlines()
    assert len(lines) == 3 + 1 + 1                  # three due, the event, the final one
    assert lines[0].startswith("waiting for telemetry")
    assert lines[1].startswith("ARMED tick 99 |")
    assert lines[3] == "emulator appeared" and lines[4].startswith("ARMED tick 99")
    assert "\x1b" not in out.getvalue()             # no escape codes in a log


def test_a_terminal_gets_the_live_view_refreshed_at_its_rate_without_a_thread(config):
    state, out = DashboardState(config), io.StringIO()
    console = Console(file=out, width=120, force_terminal=True, color_system=None)
    threads = threading.active_count()
    with LiveDashboard(state, console, refresh_hz=4) as dash:
        assert threading.active_count() == threads  # rich's refresh thread is not started
        state.telemetry(rows(np.arange(50), state=ServoState.RUNNING))
        drawn = [dash.tick(k * S // 10) for k in range(11)]       # 0 .. 1 s
    assert drawn.count(True) == 4                   # 0, 0.3 (first >= 0.25), 0.6, 0.9 s
    text = out.getvalue()
    assert "RUNNING" in text and "peak |u|" in text
    assert "late p99" not in text                   # a view, not log lines
    assert dash.draws == 5                          # and the final draw on exit


def test_refresh_rates_must_be_positive(config):
    with pytest.raises(ValueError, match="refresh_hz 0"):
        LiveDashboard(DashboardState(config), Console(file=io.StringIO()), refresh_hz=0)
