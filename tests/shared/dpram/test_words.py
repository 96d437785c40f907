"""Each side's words: heartbeat, state, faults, and the command word with its answer."""

from __future__ import annotations

import pytest

from shared.dpram import Command, CommandResult, Dpram, pack_command, unpack_command


@pytest.fixture
def pair(cfg):
    with Dpram.create(cfg) as pc, Dpram.attach(cfg) as dsp:
        yield pc, dsp


def test_a_command_is_posted_read_and_acknowledged_with_its_serial(pair):
    pc, dsp = pair
    assert dsp.peer_command() == 0 and pc.peer_command() == 0
    serial = pc.post_command(Command.ARM)
    word = dsp.peer_command()
    assert unpack_command(word) == (serial, Command.ARM, CommandResult.PENDING) == (1, 1, 0)
    dsp.acknowledge(word, CommandResult.ACCEPTED)
    assert unpack_command(pc.peer_command()) == (1, Command.ARM, CommandResult.ACCEPTED)
    assert pc.post_command(Command.EMERGENCY_STOP) == 2
    word = dsp.peer_command()
    dsp.acknowledge(word, CommandResult.REFUSED)
    assert unpack_command(pc.peer_command()) == (2, Command.EMERGENCY_STOP,
                                                 CommandResult.REFUSED)


def test_the_same_command_twice_is_two_commands(pair):
    pc, dsp = pair
    pc.post_command(Command.HOLD)
    first = dsp.peer_command()
    pc.post_command(Command.HOLD)
    assert dsp.peer_command() != first


@pytest.mark.parametrize("serial", [0, 1, 2**47 - 1])
@pytest.mark.parametrize("command", list(Command))
@pytest.mark.parametrize("result", list(CommandResult))
def test_command_words_round_trip(serial, command, result):
    assert unpack_command(pack_command(serial, command, result)) == (serial, command, result)


def test_heartbeat_state_and_faults_are_seen_by_the_peer(pair):
    pc, dsp = pair
    for k in range(3):
        dsp.beat(10 + k)
    dsp.set_state(4)
    dsp.set_faults(1 << 62 | 5)
    pc.set_state(2)
    assert (pc.peer_heartbeat(), pc.peer_state(), pc.peer_faults()) == (3, 4, 1 << 62 | 5)
    assert (dsp.peer_heartbeat(), dsp.peer_state(), dsp.peer_faults()) == (0, 2, 0)


def test_a_peer_whose_heartbeat_stopped_is_not_alive(pair):
    pc, dsp = pair
    dsp.beat(1_000)
    assert pc.peer_alive(1_000 + pc.heartbeat_timeout_ns)
    assert not pc.peer_alive(1_001 + pc.heartbeat_timeout_ns)
