"""The check run once per board before the suite: can it be constructed and configured?

A board that cannot is one line (the StartupError or ConfigError, which names the board
and what failed) instead of the same traceback in every test. Imports no pytest, so that
``python -m hal.conformance`` can run it before it knows whether pytest is installed.
"""

from __future__ import annotations

from hal import create_board, load_port_class
from shared.clock import VirtualClock, WallClock
from shared.config import load_config
from shared.errors import SpmError


def default_timing(port_class) -> str:
    """The timing that matches the suite's clock: realtime on the wall clock, else lockstep."""
    return "realtime" if port_class.needs_wall_clock else "lockstep"


def suite_clock(port_class):
    """Real hardware keeps its own time: real sleeps. Else time passes only when the suite
    says (sleeping is instant), from an arbitrary non-zero start."""
    return WallClock() if port_class.needs_wall_clock else VirtualClock(1_000_000_000)


def startup_problem(name: str, config_path: str | None = None,
                    timing: str | None = None) -> str | None:
    """Why board ``name`` (with the config at ``config_path``, in ``timing``, default the
    suite's) cannot be constructed, configured and closed; None if it can."""
    try:
        cls = load_port_class(name)
        config = load_config(config_path, [f"hal.board={name}"])
        board = create_board(config, timing=timing or default_timing(cls))
        try:
            board.configure(suite_clock(cls).now_ns())
        finally:
            board.close()
    except SpmError as exc:           # names the board (or the config key) already
        return str(exc)
    except Exception as exc:          # close() or something past the registry's wrapping
        return f"board {name!r}: {type(exc).__name__}: {exc}"
    return None
