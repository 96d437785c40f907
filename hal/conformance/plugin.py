"""Pytest plugin of the conformance suite: ``--board NAME``, ``--board-config FILE``,
``--board-timing realtime|lockstep`` and the fixtures ``board_config``, ``clock``, ``timing``
and ``board`` (a configured Board, closed afterwards)."""

from __future__ import annotations

import pytest

from hal import TIMINGS, BoardState, create_board, load_port_class
from shared.clock import VirtualClock, WallClock
from shared.config import load_config


def pytest_addoption(parser) -> None:
    group = parser.getgroup("board", "board conformance (hal.conformance)")
    group.addoption("--board", action="append", default=None,
                    help="backend name (or module:Class) to run the board suite against; "
                         "may be given more than once")
    group.addoption("--board-config", default=None, help="configuration file for that board")
    group.addoption("--board-timing", default=None, choices=TIMINGS,
                    help="the board's timing (default: the one matching the clock: realtime "
                         "on the wall clock, lockstep on the virtual clock)")


def board_names(config) -> list[str]:
    """The boards to run: the --board options, else the built-in boards."""
    return list(config.getoption("--board", default=None) or ["sim", "loopback"])


def pytest_generate_tests(metafunc) -> None:
    if "board_name" in metafunc.fixturenames:
        metafunc.parametrize("board_name", board_names(metafunc.config))


@pytest.fixture
def board_config(request, board_name):
    path = request.config.getoption("--board-config", default=None)
    return load_config(path, [f"hal.board={board_name}"])


@pytest.fixture
def clock(board_config):
    cls = load_port_class(board_config.hal.board)
    # Real hardware keeps its own time: real sleeps. Else time passes only when the suite
    # says (sleeping is instant), from an arbitrary non-zero start.
    return WallClock() if cls.needs_wall_clock else VirtualClock(1_000_000_000)


@pytest.fixture
def timing(request, clock):
    """The timing the board runs in: --board-timing, else the one matching the clock."""
    chosen = request.config.getoption("--board-timing", default=None)
    if chosen is not None:
        return chosen
    return "realtime" if isinstance(clock, WallClock) else "lockstep"


@pytest.fixture
def board(board_config, clock, timing):
    b = create_board(board_config, timing=timing)
    b.configure(clock.now_ns())
    try:
        yield b
    finally:
        b.close()
        assert b.state is BoardState.CLOSED
