"""Fixtures of the servo node's tests."""

from __future__ import annotations

import os

import pytest

from hal import create_board
from shared.config import load_config
from shared.dpram import Dpram, Side


@pytest.fixture()
def loop_rig():
    """(config, board, dsp, pc): the loopback board configured and active, a real dual-port
    RAM with both sides in this process, for a ServoLoop on virtual time; closed after."""
    config = load_config(overrides=[f'dpram.instance="t-loop-{os.getpid()}"'])
    board = create_board(config, "loopback")
    dsp = Dpram.create(config.dpram, Side.DSP)
    pc = Dpram.attach(config.dpram, Side.PC)
    try:
        board.configure(0)
        board.activate()
        yield config, board, dsp, pc
    finally:
        board.close()
        pc.close()
        dsp.close()
