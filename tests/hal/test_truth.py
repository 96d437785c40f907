"""The optional truth interface (RawPort.truth_into -> Board.truth_*): the simulated board
gives the plant's true leg lengths and pose at the read's instant; others say they cannot."""

from __future__ import annotations

import numpy as np
import pytest

from hal import Command, RawPort, create_board


def test_sim_board_gives_the_truth_of_the_read(config):
    board = create_board(config, timing="lockstep")
    try:
        board.configure(0)
        board.activate()
        cmd = Command()
        for k in range(5):
            fb = board.read(k * 1_000_000, 1_000_000)
            assert board.truth_valid
            # the counts are the truth quantised (2.08 um) and homed at the same pose
            count_m = config.actuator.metres_per_count
            assert np.abs(fb.leg_length_m - board.truth_l_m).max() <= count_m
            board.write(k * 1_000_000, 1_000_000, cmd)
        assert board.truth_pose_m_rad == pytest.approx(np.zeros(6), abs=1e-3)
    finally:
        board.close()


def test_loopback_board_has_no_truth(config):
    board = create_board(config, "loopback")
    try:
        board.configure(0)
        board.read(0, 1_000_000)
        assert not board.truth_valid
    finally:
        board.close()


def test_a_port_without_truth_is_not_asked_every_read(config, monkeypatch):
    """Board decides once, when built, that a port which does not override
    RawPort.truth_into has no truth: the default is then not called on every read."""
    calls = []

    def default(self, leg_length_m, pose_m_rad):
        calls.append(1)
        return False

    monkeypatch.setattr(RawPort, "truth_into", default)
    board = create_board(config, "loopback")
    try:
        board.configure(0)
        for k in range(3):
            board.read(k * 1_000_000, 1_000_000)
        assert calls == [] and not board.truth_valid
    finally:
        board.close()
