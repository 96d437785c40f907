"""Pytest plugin of the conformance suite: ``--board NAME``, ``--board-config FILE`` and the
fixtures ``board_config``, ``clock`` and ``board`` (a configured Board, closed afterwards)."""

from __future__ import annotations

import time

import pytest

from hal import BoardState, create_board, load_port_class
from shared.config import load_config


def pytest_addoption(parser) -> None:
    group = parser.getgroup("board", "board conformance (hal.conformance)")
    group.addoption("--board", action="append", default=None,
                    help="backend name (or module:Class) to run the board suite against; "
                         "may be given more than once")
    group.addoption("--board-config", default=None, help="configuration file for that board")


class VirtualClock:
    """Time for a board that takes time only from its caller: sleeping is instant."""

    def __init__(self) -> None:
        self.t_ns = 1_000_000_000

    def now_ns(self) -> int:
        return self.t_ns

    def sleep_ns(self, dt_ns: int) -> None:
        self.t_ns += int(dt_ns)


class WallClock:
    """The wall clock, for real hardware (its watchdog runs on its own oscillator)."""

    def now_ns(self) -> int:
        return time.perf_counter_ns()

    def sleep_ns(self, dt_ns: int) -> None:
        time.sleep(dt_ns * 1e-9)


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
    return WallClock() if cls.needs_wall_clock else VirtualClock()


@pytest.fixture
def board(board_config, clock):
    b = create_board(board_config)
    b.configure(clock.now_ns())
    try:
        yield b
    finally:
        b.close()
        assert b.state is BoardState.CLOSED
