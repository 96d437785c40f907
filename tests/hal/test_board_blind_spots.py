"""The board contract where the older tests did not look: spare DAC channels going back to
0 V, and the loopback (driver template) watchdog's exact deadline."""

from __future__ import annotations

import numpy as np
import pytest

from hal import Command, Status, create_board
from tests.hal.sim_helpers import PERIOD_NS, sim_config


@pytest.fixture
def make_board():
    """A configured, active board of each built-in backend (closed at teardown)."""
    made = []

    def make(name: str, *overrides: str):
        b = create_board(sim_config(f"hal.board={name}", *overrides))
        b.configure(0)
        b.activate()
        made.append(b)
        return b

    yield make
    for b in made:
        b.close()


@pytest.mark.parametrize("name", ["sim", "loopback"])
def test_spare_dacs_return_to_zero_when_set_back_to_zero(make_board, name):
    board = make_board(name)
    cmd = Command()
    cmd.aux_v[:] = [2.5, -1.25]
    board.read(0, PERIOD_NS)
    board.write(0, PERIOD_NS, cmd)
    lsb_v = 10 / 2048
    assert board.read(PERIOD_NS, PERIOD_NS).dac_v[6:] == pytest.approx([2.5, -1.25],
                                                                      abs=lsb_v / 2)
    for aux in ([0.0, -1.25], [0.0, 0.0]):       # one channel back, then both
        cmd.aux_v[:] = aux
        board.write(PERIOD_NS, PERIOD_NS, cmd)
        assert board.read(PERIOD_NS, PERIOD_NS).dac_v[6:] == pytest.approx(aux, abs=lsb_v / 2)
    assert np.all(board.read(PERIOD_NS, PERIOD_NS).dac_v == 0.0)       # exactly 0 V


def _driving_loopback(make_board):
    board = make_board("loopback")
    cmd = Command()
    cmd.enable = True
    cmd.force_n[:] = 100.0
    board.read(0, PERIOD_NS)
    board.write(0, PERIOD_NS, cmd)
    return board, cmd, round(board.config.hal.watchdog.timeout_s * 1e9)


def test_loopback_watchdog_a_write_exactly_timeout_after_the_last_finds_it_bitten(make_board):
    board, cmd, timeout_ns = _driving_loopback(make_board)
    board.write(timeout_ns, PERIOD_NS, cmd)               # exactly on the deadline: too late
    fb = board.read(timeout_ns, PERIOD_NS)
    assert fb.status & Status.WATCHDOG
    assert np.all(fb.dac_v == 0.0) and fb.amp_enabled == 0


def test_loopback_watchdog_a_write_one_ns_before_the_deadline_is_in_time(make_board):
    board, cmd, timeout_ns = _driving_loopback(make_board)
    board.write(timeout_ns - 1, PERIOD_NS, cmd)
    fb = board.read(timeout_ns - 1, PERIOD_NS)
    assert not fb.status & Status.WATCHDOG
    assert np.all(fb.dac_v[:6] > 1.0) and fb.amp_enabled == 0b111111
    fb = board.read(2 * timeout_ns - 1, PERIOD_NS)        # and timeout after that one: bitten
    assert fb.status & Status.WATCHDOG and np.all(fb.dac_v == 0.0)
