"""The live dashboard (docs/monitor.md): a functional core and a thin shell.

- ``DashboardState(config)``: what the view shows, fed like a run-log sink (``telemetry``,
  ``dynamics``) and by the PC's status (``pc_status``); ``render()`` (rich) and
  ``log_line()`` (plain) of its present state. No clock, no I/O.
- ``LiveDashboard(state, console, refresh_hz=4)``: draws it from the caller's thread when
  due: ``rich.live.Live`` on a terminal, a log line every few seconds otherwise.
- ``TickWindow``: the last second of ticks the windowed figures come from.
- ``pc_host.dashboard._monitor.Monitor``: ``spm monitor``'s zenoh side (imported by that
  command only: it is the one user of zenoh's subscriber side).
"""

from pc_host.dashboard._live import LiveDashboard
from pc_host.dashboard._state import NEAR_LIMIT, WINDOW_S, DashboardState
from pc_host.dashboard._window import TickWindow, WindowStats

__all__ = ["NEAR_LIMIT", "WINDOW_S", "DashboardState", "LiveDashboard", "TickWindow",
           "WindowStats"]
