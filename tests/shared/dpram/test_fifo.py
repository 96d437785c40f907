"""The setpoint FIFO: order, fill level, wrap-around, full, underflow, a torn slot."""

from __future__ import annotations

import collections
import dataclasses

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from shared import records
from shared.dpram import Dpram, Side, Status
from tests.shared.dpram.procs import CTX, child, push_setpoints, wait_beating


def setpoint(tick: int) -> np.ndarray:
    sp = np.zeros((), records.SETPOINT)
    sp["tick"] = tick
    sp["l_d_m"] = 0.6 + tick * 1e-6
    sp["l_dot_d_mps"] = -tick * 1e-3
    sp["l_dd_d_mps2"] = np.arange(6) + tick
    return sp


@pytest.fixture
def fifo(cfg):
    """Both ends of a FIFO with the crc32 guard on (it matters for a torn slot only)."""
    cfg = dataclasses.replace(cfg, checksum="on")
    with Dpram.create(cfg) as pc, Dpram.attach(cfg) as dsp:
        yield pc.setpoints, dsp.setpoints


def test_entries_come_out_in_order_whole_and_the_level_counts_them(fifo):
    prod, cons = fifo
    out = np.zeros((), records.SETPOINT)
    for k in range(5):
        assert prod.push(setpoint(k)) == Status.OK
        assert (prod.level(), cons.level()) == (k + 1, k + 1)
    for k in range(5):
        assert cons.pop(out) == Status.OK
        assert out.tobytes() == setpoint(k).tobytes()
        assert cons.level() == 4 - k


def test_a_full_fifo_refuses_the_push_and_keeps_every_entry(fifo):
    prod, cons = fifo
    for k in range(8):
        assert prod.push(setpoint(k)) == Status.OK
    assert prod.push(setpoint(8)) == Status.FULL
    assert (prod.level(), prod.full) == (8, 1)
    out = np.zeros((), records.SETPOINT)
    assert [cons.pop(out) == Status.OK and int(out["tick"]) for _ in range(8)] == list(range(8))


def test_an_empty_fifo_underflows_without_touching_the_record(fifo):
    prod, cons = fifo
    out = setpoint(77)
    assert cons.pop(out) == Status.EMPTY
    assert (out["tick"], cons.underflows) == (77, 1)
    prod.push(setpoint(1))
    assert cons.pop(out) == Status.OK
    assert cons.pop(out) == Status.EMPTY and out["tick"] == 1
    assert cons.underflows == 2


def test_wrap_around_many_times_keeps_order(fifo):
    prod, cons = fifo
    out = np.zeros((), records.SETPOINT)
    sent = got = 0
    for _ in range(100):  # 100 rounds of 5 in, 5 out through 8 slots: 62 wraps
        for _ in range(5):
            assert prod.push(setpoint(sent)) == Status.OK
            sent += 1
        for _ in range(5):
            assert cons.pop(out) == Status.OK
            assert out["tick"] == got
            got += 1
    assert cons.level() == 0 and prod._head[0] == 500


def test_a_slot_whose_crc_fails_is_not_popped(fifo):
    prod, cons = fifo
    prod.push(setpoint(3))
    cons._slots[0][1][40] ^= 1
    out = np.zeros((), records.SETPOINT)
    assert cons.pop(out) == Status.TORN
    assert (cons.level(), cons.torn) == (1, 1)
    cons._slots[0][1][40] ^= 1
    assert cons.pop(out) == Status.OK and out["tick"] == 3


@given(st.binary(max_size=400))
@settings(max_examples=80, deadline=None)
def test_the_compiled_crc32_is_zlibs(data):
    """The DSP's pop checks the crc32 the PC's push wrote with zlib."""
    import zlib

    from shared.dpram._kernels import crc32
    assert crc32(np.frombuffer(bytearray(data), np.uint8)) == zlib.crc32(data)


def test_a_pop_into_something_not_a_writable_setpoint_is_bad_record(fifo):
    prod, cons = fifo
    prod.push(setpoint(1))
    out = np.zeros((), records.SETPOINT)
    out.flags.writeable = False
    for wrong in (out, np.zeros((), records.DYNAMICS), np.zeros(2, records.SETPOINT), None):
        assert cons.pop(wrong) == Status.BAD_RECORD
    assert cons.level() == 1                      # nothing taken


# Each example creates and removes its own segment under the fixture's name.
@settings(max_examples=60, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(ops=st.lists(st.integers(min_value=0, max_value=3), max_size=80))
def test_the_fifo_behaves_as_a_bounded_queue(cfg, ops):
    """Against a deque of capacity 8: push (op 0-1) or pop (op 2-3), any interleaving."""
    with Dpram.create(cfg) as pc, Dpram.attach(cfg) as dsp:
        model: collections.deque = collections.deque()
        out = np.zeros((), records.SETPOINT)
        for i, op in enumerate(ops):
            if op < 2:
                status = pc.setpoints.push(setpoint(i))
                assert status == (Status.FULL if len(model) == 8 else Status.OK)
                if status == Status.OK:
                    model.append(i)
            else:
                status = dsp.setpoints.pop(out)
                assert status == (Status.OK if model else Status.EMPTY)
                if model:
                    assert out["tick"] == model.popleft()
            assert dsp.setpoints.level() == len(model)


def test_withdraw_takes_back_what_was_not_popped_and_the_next_push_comes_out_next(fifo):
    prod, cons = fifo
    out = np.zeros((), records.SETPOINT)
    for k in range(7):                   # across the 8 slots' wrap on the second round
        assert prod.push(setpoint(k)) == Status.OK
    for k in range(3):
        assert cons.pop(out) == Status.OK and out["tick"] == k
    assert prod.withdraw() == 4 and (prod.level(), cons.level()) == (0, 0)
    assert cons.pop(out) == Status.EMPTY and prod.withdraw() == 0
    for k in (100, 101):
        assert prod.push(setpoint(k)) == Status.OK
    for k in (100, 101):
        assert cons.pop(out) == Status.OK and out["tick"] == k
    assert cons.pop(out) == Status.EMPTY


def test_entries_cross_processes_in_order(cfg):
    """A spawned producer pushes 20000 entries through 8 slots while this side pops."""
    n = 20_000
    dsp = Dpram.create(cfg, side=Side.DSP)
    try:
        ready = CTX.Event()
        with child(push_setpoints, cfg, n, ready) as proc:
            assert wait_beating(dsp, ready), "the producer did not attach"
            out = np.zeros((), records.SETPOINT)
            got = 0
            for i in range(1 << 40):  # bounded by the producer's life
                status = dsp.setpoints.pop(out)
                if status == Status.OK:
                    assert out["tick"] == got and out["l_d_m"][0] == got * 1e-3
                    got += 1
                    if got == n:
                        break
                elif i & 0xFFF == 0 and not proc.is_alive() and dsp.setpoints.level() == 0:
                    break
            proc.join(30)
            assert proc.exitcode == 0
        assert got == n
    finally:
        dsp.close()
