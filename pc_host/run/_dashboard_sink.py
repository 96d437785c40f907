"""The live dashboard as a run-log sink: the PC host's drains feed it and refresh it."""

from __future__ import annotations

import numpy as np

from shared.clock import now_ns


class DashboardSink:
    """``telemetry``/``dynamics``/``status`` into a DashboardState, then a refresh of the
    LiveDashboard when one is due (from the PC host's own thread, between its drains)."""

    def __init__(self, state, live):
        self.state, self.live = state, live

    def telemetry(self, rows: np.ndarray) -> None:
        self.state.telemetry(rows)
        self.live.tick(now_ns())

    def dynamics(self, rows: np.ndarray) -> None:
        self.state.dynamics(rows)

    def status(self, status: dict) -> None:
        self.state.pc_status(status, int(status.get("telemetry_lost", 0)))
        self.live.tick(now_ns())
