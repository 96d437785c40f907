"""The dashboard's shell: draws a ``DashboardState`` when due, from the caller's thread.

On a terminal it is a ``rich.live.Live`` with auto-refresh off (rich would otherwise start a
thread of its own that renders while the caller feeds the state); ``tick(now_ns)`` redraws
when a refresh is due. When the console is not a terminal (a pipe, a file, CI) it prints
``state.log_line()`` every ``log_s`` seconds instead, and once more at the end. The caller
passes its clock's time, so a lock-step run draws by virtual time and a test by any time.
"""

from __future__ import annotations

from rich.console import Console
from rich.live import Live

from shared.clock import seconds_to_ns

LOG_S = 5.0             # a plain log line this often when the console is not a terminal


class LiveDashboard:
    """``with LiveDashboard(state, console) as dash: ... dash.tick(now_ns) ...``.

    refresh_hz: redraws a second on a terminal; log_s: seconds between log lines otherwise.
    ``event(text)`` prints one line (above the live view on a terminal).
    """

    def __init__(self, state, console: Console, refresh_hz: float = 4, log_s: float = LOG_S):
        if not refresh_hz > 0 or not log_s > 0:
            raise ValueError(f"live dashboard: found refresh_hz {refresh_hz!r}, log_s "
                             f"{log_s!r}, expected both > 0")
        self.state, self.console = state, console
        self.terminal = console.is_terminal
        self.period_ns = seconds_to_ns(1 / refresh_hz if self.terminal else log_s)
        self._live: Live | None = None
        self._due_ns: int | None = None
        self.draws = 0

    def __enter__(self) -> LiveDashboard:
        if self.terminal:
            # redirect off: a print of ours or the caller's goes through console.print,
            # which Live already places above the view; sys.stdout is left alone.
            self._live = Live(self.state.render(), console=self.console, auto_refresh=False,
                              redirect_stdout=False, redirect_stderr=False)
            self._live.start()
        return self

    def tick(self, now_ns: int) -> bool:
        """Draw if a refresh (or log line) is due at ``now_ns``; True if it drew."""
        if self._due_ns is not None and now_ns < self._due_ns:
            return False
        self._due_ns = now_ns + self.period_ns
        self.draw()
        return True

    def draw(self) -> None:
        self.draws += 1
        if self._live is not None:
            self._live.update(self.state.render(), refresh=True)
        else:
            self.console.print(self.state.log_line(), markup=False, highlight=False,
                               soft_wrap=True)

    def event(self, text: str) -> None:
        """One line now: an appearance, a disappearance, a message of the run."""
        self.console.print(text, markup=False, highlight=False, soft_wrap=True)

    def __exit__(self, *exc) -> None:
        try:
            self.draw()         # the final state, whatever the refresh schedule
        finally:
            if self._live is not None:
                self._live.stop()
                self._live = None
