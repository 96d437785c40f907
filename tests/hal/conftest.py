"""Fixtures of the HAL tests. ``--board NAME`` (only when tests/hal is on the command line,
e.g. ``pytest tests/hal --board myboard``) runs the conformance suite against that backend;
by default it runs against the built-in ``sim`` and ``loopback`` boards."""

from __future__ import annotations

import pytest

from hal import create_board
from hal.conformance.plugin import (  # noqa: F401  (hooks and fixtures of the suite)
    board,
    board_config,
    clock,
    pytest_addoption,
    pytest_generate_tests,
    pytest_runtest_call,
    pytest_runtest_setup,
    pytest_runtest_teardown,
    timing,
)
from tests.hal.sim_helpers import sim_config


@pytest.fixture
def make_sim():
    """Factory of configured simulated boards (closed at teardown)."""
    made = []

    def make(*overrides: str, t_ns: int = 0, timing: str = "lockstep"):
        b = create_board(sim_config("hal.board=sim", *overrides), timing=timing)
        b.configure(t_ns)
        made.append(b)
        return b

    yield make
    for b in made:
        b.close()
