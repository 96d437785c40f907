"""Pytest plugin of the conformance suite: ``--board NAME``, ``--board-config FILE``,
``--board-timing realtime|lockstep``, ``--board-test-timeout S`` and the fixtures
``board_config``, ``clock``, ``timing`` and ``board`` (a configured Board, closed
afterwards).

A board that cannot be constructed or configured fails its first test with one line and
skips the rest ("not run"). Each phase of each suite test (setup, call, teardown) runs under
a deadline (hal.conformance._deadline), so a driver that blocks fails that test instead of
hanging the run.
"""

from __future__ import annotations

import pytest

from hal import TIMINGS, BoardState, create_board, load_port_class
from hal.conformance._deadline import DEFAULT_TIMEOUT_S, deadline
from hal.conformance._startup import default_timing, startup_problem, suite_clock
from shared.config import load_config

_STARTUP = pytest.StashKey[dict]()     # board name -> its problem (None: it starts)


def pytest_addoption(parser) -> None:
    group = parser.getgroup("board", "board conformance (hal.conformance)")
    group.addoption("--board", action="append", default=None,
                    help="backend name (or module:Class) to run the board suite against; "
                         "may be given more than once")
    group.addoption("--board-config", default=None, help="configuration file for that board")
    group.addoption("--board-timing", default=None, choices=TIMINGS,
                    help="the board's timing (default: the one matching the clock: realtime "
                         "on the wall clock, lockstep on the virtual clock)")
    group.addoption("--board-test-timeout", default=DEFAULT_TIMEOUT_S, type=float,
                    metavar="S",
                    help="seconds each phase of a suite test may take before it fails "
                         f"(default {DEFAULT_TIMEOUT_S:g}; 0: no limit)")


def board_names(config) -> list[str]:
    """The boards to run: the --board options, else the built-in boards."""
    return list(config.getoption("--board", default=None) or ["sim", "loopback"])


def pytest_generate_tests(metafunc) -> None:
    if "board_name" in metafunc.fixturenames:
        metafunc.parametrize("board_name", board_names(metafunc.config))


def _bounded(item):
    """Run one phase of a suite test (one that takes a board) under its deadline."""
    if "board_name" not in getattr(item, "fixturenames", ()):
        return (yield)
    seconds = item.config.getoption("--board-test-timeout", default=DEFAULT_TIMEOUT_S)
    with deadline(seconds, item.nodeid):
        return (yield)


@pytest.hookimpl(wrapper=True)
def pytest_runtest_setup(item):
    return (yield from _bounded(item))


@pytest.hookimpl(wrapper=True)
def pytest_runtest_call(item):
    return (yield from _bounded(item))


@pytest.hookimpl(wrapper=True)
def pytest_runtest_teardown(item, nextitem):
    return (yield from _bounded(item))


@pytest.fixture
def board_config(request, board_name):
    """The board's resolved Config, once the board is known to start (else: the first test
    fails with why, the others are skipped)."""
    path = request.config.getoption("--board-config", default=None)
    checked = request.config.stash.setdefault(_STARTUP, {})
    first = board_name not in checked
    if first:
        checked[board_name] = startup_problem(
            board_name, path, request.config.getoption("--board-timing", default=None))
    problem = checked[board_name]
    if problem is not None:
        if first:
            pytest.fail(problem, pytrace=False)
        pytest.skip(f"not run: board {board_name!r} cannot be constructed or configured "
                    "(its first test says why)")
    return load_config(path, [f"hal.board={board_name}"])


@pytest.fixture
def clock(board_config):
    return suite_clock(load_port_class(board_config.hal.board))


@pytest.fixture
def timing(request, board_config):
    """The timing the board runs in: --board-timing, else the one matching the clock."""
    chosen = request.config.getoption("--board-timing", default=None)
    return chosen or default_timing(load_port_class(board_config.hal.board))


@pytest.fixture
def board(board_config, clock, timing):
    b = create_board(board_config, timing=timing)
    b.configure(clock.now_ns())
    try:
        yield b
    finally:
        b.close()
        assert b.state is BoardState.CLOSED
