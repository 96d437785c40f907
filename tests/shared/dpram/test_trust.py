"""Words of the other side checked, not trusted: PIDs (any int answered, EPERM counts as a
process), segments of another user refused by name, a corrupt command word named, the
FIFO level range-checked, the hand-over words (session), and the telemetry ring counting as
lost only what a reader missed after its attach."""

from __future__ import annotations

import os
import pwd

import numpy as np
import pytest

from shared import records
from shared.dpram import (
    Command,
    CommandResult,
    Dpram,
    Side,
    Status,
    pid_alive,
    reap,
    segment_path,
    unpack_command,
)
from shared.dpram import _segment as segment_module
from shared.errors import OperationError, StartupError

CAP = 64


@pytest.mark.parametrize("pid", [2**31, 2**63 - 1, -(2**63), -1, 0, (1 << 22) + 1])
def test_pid_alive_answers_any_word_without_raising(pid):
    assert pid_alive(pid) is False


def test_a_process_we_may_not_signal_is_alive(monkeypatch):
    """kill(pid, 0) failing with EPERM: the process exists, owned by another user."""
    def kill(pid, sig):
        raise PermissionError(1, "Operation not permitted")
    monkeypatch.setattr(segment_module.os, "kill", kill)
    assert pid_alive(4242) is True


def test_a_gone_process_is_not_alive(monkeypatch):
    def kill(pid, sig):
        raise ProcessLookupError(3, "No such process")
    monkeypatch.setattr(segment_module.os, "kill", kill)
    assert pid_alive(4242) is False


def _nobody() -> int:
    try:
        return pwd.getpwnam("nobody").pw_uid
    except KeyError:
        return 65534


@pytest.mark.skipif(os.geteuid() != 0, reason="chown to another user needs root")
def test_a_segment_of_another_user_is_refused_by_name_and_never_removed(cfg):
    with Dpram.create(cfg, Side.DSP) as dsp:
        path = dsp.segment.path
        os.chown(path, _nobody(), -1)
        try:
            for attempt in (lambda: Dpram.attach(cfg, Side.PC),
                            lambda: Dpram.create(cfg, Side.DSP),
                            lambda: reap(cfg.instance, 0)):
                with pytest.raises(StartupError, match=f"owned by uid {_nobody()}") as info:
                    attempt()
                assert path in str(info.value) and "uid 0" in str(info.value)
            assert os.path.exists(path)
        finally:
            os.chown(path, 0, -1)


def test_a_segment_we_may_not_open_is_a_message_naming_path_and_owner(cfg, monkeypatch):
    with Dpram.create(cfg, Side.DSP):
        path = segment_path(cfg.instance)
        real = os.open

        def denied(p, *args, **kwargs):
            if p == path:
                raise PermissionError(13, "Permission denied", p)
            return real(p, *args, **kwargs)
        monkeypatch.setattr(segment_module.os, "open", denied)
        for attempt in (lambda: Dpram.attach(cfg, Side.PC), lambda: reap(cfg.instance, 0)):
            with pytest.raises(StartupError, match="permission denied") as info:
                attempt()
            assert path in str(info.value) and "owned by uid" in str(info.value)


@pytest.mark.parametrize(("word", "says"), [
    (0x1_00FF, "command code 255"), (0x1_0901, "command result 9"), (-1, "command word -1")])
def test_a_corrupt_command_word_is_named_not_a_traceback(word, says):
    with pytest.raises(OperationError, match=says):
        unpack_command(word)


def test_a_fifo_head_out_of_range_is_corrupt_not_an_index(cfg):
    with Dpram.create(cfg, Side.DSP) as dsp, Dpram.attach(cfg, Side.PC) as pc:
        m = dsp.segment.map
        head = dsp.segment.buf[m.fifo_head:m.fifo_head + 8].cast("Q")
        out = np.zeros((), records.SETPOINT)
        tail = dsp.segment.buf[m.fifo_tail:m.fifo_tail + 8].cast("Q")
        for bad in (2**64 - 1, cfg.fifo_capacity + 1):
            head[0] = bad                      # the DSP's view of the PC's word
            assert dsp.setpoints.level() == -1
            assert dsp.setpoints.pop(out) == Status.CORRUPT
            tail[0] = bad                      # the PC's view of the DSP's word
            assert pc.setpoints.push(out) == Status.CORRUPT
        head.release()
        tail.release()


def test_a_new_session_empties_the_fifo_and_resets_the_answers(cfg):
    with Dpram.create(cfg, Side.DSP) as dsp, Dpram.attach(cfg, Side.PC) as pc:
        entry = np.zeros((), records.SETPOINT)
        for _ in range(5):
            pc.setpoints.push(entry)
        serial = pc.post_command(Command.ARM)
        dsp.acknowledge(dsp.peer_command(), CommandResult.ACCEPTED)
        pc.dynamics.write(np.zeros((), records.DYNAMICS))
        session = pc.open_session()
        assert session == 1 and not pc.session_taken()
        assert unpack_command(pc._own[5])[1] == Command.NONE      # reset, its serial kept
        assert dsp.dynamics.read(np.zeros((), records.DYNAMICS)) == Status.EMPTY
        assert dsp.take_session(dsp.peer_session()) == 5
        assert pc.session_taken() and dsp.setpoints.level() == 0
        assert dsp.peer_command() >> 16 == serial and pc.peer_command() == 0
        assert pc.post_command(Command.ARM) == serial + 1          # above every answer
        assert pc.open_session() == 2                              # sessions only grow


def test_a_new_reader_of_a_wrapped_ring_counts_nothing_lost(cfg):
    """A reader attached to a ring that has wrapped starts at the oldest record kept (its
    position, ``next``), and what the writer overwrites of that history before the first
    read is not lost: only records written after the attach can be."""
    with Dpram.create(cfg) as pc, Dpram.attach(cfg) as dsp:
        rec, out = np.zeros((), records.TELEMETRY), np.zeros((), records.TELEMETRY)
        for n in range(3 * CAP):
            rec["feedback"]["tick"] = n
            dsp.telemetry.write(rec)
        late = Dpram.attach(cfg, pc.side)
        try:
            ring = late.telemetry
            assert ring.next == 2 * CAP and ring.lag() == CAP
            for n in range(3 * CAP, 3 * CAP + 10):        # before the first read
                rec["feedback"]["tick"] = n
                dsp.telemetry.write(rec)
            assert ring.read(out) == Status.OK
            assert int(out["feedback"]["tick"]) == 2 * CAP + 10
            assert (ring.lost, ring.before_attach) == (0, 2 * CAP + 10)
            for n in range(3 * CAP + 10, 4 * CAP + 20):   # the reader falls behind
                rec["feedback"]["tick"] = n
                dsp.telemetry.write(rec)
            assert ring.read(out) == Status.OK
            # 3 CAP .. 3 CAP + 19: written after the attach, overwritten unread: lost
            # of the 3 CAP records of before the attach, one (2 CAP + 10) was read
            assert ring.lost == 20 and ring.before_attach == 3 * CAP - 1
            assert int(out["feedback"]["tick"]) == 3 * CAP + 20
            assert 2 + ring.lost + ring.lag() + ring.before_attach == 4 * CAP + 20
        finally:
            late.close()
