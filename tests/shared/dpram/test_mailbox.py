"""The seqlock mailboxes in one process: statuses, torn detection, re-attached writers."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from shared import records
from shared.dpram import Dpram, Status


@pytest.fixture(params=["off", "on"])
def pair(cfg, request):
    """Both sides, without and with the crc32 guard."""
    cfg = dataclasses.replace(cfg, checksum=request.param)
    with Dpram.create(cfg) as pc, Dpram.attach(cfg) as dsp:
        yield pc, dsp


def feedback(tick: int) -> np.ndarray:
    fb = np.zeros((), records.SERVO_FEEDBACK)
    fb["tick"], fb["t_ns"] = tick, 1000 * tick
    fb["l_m"] = 0.6 + 1e-3 * np.arange(6)
    fb["state"], fb["faults"] = 3, 1 << 40
    return fb


def test_a_mailbox_never_written_reads_empty_and_leaves_the_record(pair):
    pc, _ = pair
    out = feedback(99)
    assert pc.feedback.read(out) == Status.EMPTY
    assert out["tick"] == 99


def test_a_write_reads_back_whole_once_then_same(pair):
    pc, dsp = pair
    out = np.zeros((), records.SERVO_FEEDBACK)
    assert dsp.feedback.write(feedback(7)) == Status.OK
    assert pc.feedback.read(out) == Status.OK
    assert out.tobytes() == feedback(7).tobytes()
    assert pc.feedback.read(out) == Status.SAME
    assert dsp.feedback.write(feedback(8)) == Status.OK
    assert pc.feedback.read(out) == Status.OK and out["tick"] == 8
    assert pc.feedback.writes() == 2


def test_the_dynamics_mailbox_goes_from_pc_to_dsp(pair):
    pc, dsp = pair
    dyn = np.zeros((), records.DYNAMICS)
    dyn["tick"], dyn["m_kg"], dyn["valid"] = 41, np.eye(6) * 12.5, 1
    out = np.zeros((), records.DYNAMICS)
    assert pc.dynamics.write(dyn) == Status.OK
    assert dsp.dynamics.read(out) == Status.OK
    assert out.tobytes() == dyn.tobytes()


@pytest.mark.parametrize("bad", [np.zeros((), records.DYNAMICS), np.zeros(1, records.SERVO_FEEDBACK),
                                 b"\x00" * records.SERVO_FEEDBACK.itemsize, None])
def test_a_record_of_another_kind_is_refused_with_a_status(pair, bad):
    pc, dsp = pair
    assert dsp.feedback.write(bad) == Status.BAD_RECORD
    assert pc.feedback.read(bad) == Status.BAD_RECORD
    assert pc.feedback.writes() == 0


def test_a_write_under_way_is_retried_then_reported_torn(pair):
    """A writer that stopped mid-write (seq odd) is never read as data: the reader tries
    read_retries times, counts each, and says TORN."""
    pc, dsp = pair
    dsp.feedback.write(feedback(1))
    ctl = dsp.feedback._ctl
    ctl[0] = ctl[0] + 1  # what a writer leaves when killed between its two seq stores
    out = np.zeros((), records.SERVO_FEEDBACK)
    assert pc.feedback.read(out) == Status.TORN
    assert (pc.feedback.retries, pc.feedback.torn) == (8, 1)


def test_a_payload_that_does_not_match_its_crc_is_reported_torn(cfg):
    """The ordering-independent guard: bytes of another write under an even seq."""
    cfg = dataclasses.replace(cfg, checksum="on")
    with Dpram.create(cfg) as pc, Dpram.attach(cfg) as dsp:
        dsp.feedback.write(feedback(1))
        data = dsp.feedback._data
        data[8] ^= 0xFF
        out = np.zeros((), records.SERVO_FEEDBACK)
        assert pc.feedback.read(out) == Status.TORN
        data[8] ^= 0xFF
        assert pc.feedback.read(out) == Status.OK and out["tick"] == 1


def test_a_reattached_writer_continues_the_sequence_after_one_died_mid_write(cfg):
    with Dpram.create(cfg) as pc:
        dsp = Dpram.attach(cfg)
        dsp.feedback.write(feedback(1))
        dsp.feedback._ctl[0] = 3  # died mid-write of the second record
        dsp.close()
        out = np.zeros((), records.SERVO_FEEDBACK)
        dsp = Dpram.attach(cfg)
        try:
            assert dsp.feedback.write(feedback(2)) == Status.OK
            assert pc.feedback.read(out) == Status.OK and out["tick"] == 2
            assert pc.feedback.writes() == 3  # the aborted write is counted
        finally:
            dsp.close()


def test_a_read_only_record_is_refused_not_written(pair):
    pc, dsp = pair
    dsp.feedback.write(feedback(1))
    out = np.zeros((), records.SERVO_FEEDBACK)
    out.flags.writeable = False
    assert pc.feedback.read(out) == Status.BAD_RECORD


def test_read_new_says_same_without_touching_the_record(pair):
    """read_new: OK and a copy for a new write; SAME with ``out`` left as the caller has it
    (read fills it again on SAME); OK again after the next write."""
    pc, dsp = pair
    dyn = np.zeros((), records.DYNAMICS)
    dyn["tick"], dyn["valid"] = 5, 1
    out = np.zeros((), records.DYNAMICS)
    assert dsp.dynamics.read_new(out) == Status.EMPTY
    pc.dynamics.write(dyn)
    assert dsp.dynamics.read_new(out) == Status.OK and out.tobytes() == dyn.tobytes()
    out["tick"] = -1                               # the caller's own change
    assert dsp.dynamics.read_new(out) == Status.SAME and out["tick"] == -1
    assert dsp.dynamics.read(out) == Status.SAME and out["tick"] == 5   # read refills
    dyn["tick"] = 6
    pc.dynamics.write(dyn)
    assert dsp.dynamics.read_new(out) == Status.OK and out["tick"] == 6


def test_read_new_after_a_read_reports_a_write_under_way_as_torn(pair):
    """The shortcut holds only for the sequence already read: a writer stopped mid-write
    (seq odd) is retried and reported TORN, never SAME."""
    pc, dsp = pair
    out = np.zeros((), records.DYNAMICS)
    pc.dynamics.write(out)
    assert dsp.dynamics.read_new(out) == Status.OK
    pc.dynamics._ctl[0] += 1
    assert dsp.dynamics.read_new(out) == Status.TORN
    assert dsp.dynamics.read_new(np.zeros(1, records.DYNAMICS)) == Status.BAD_RECORD
