"""The hot path keeps nothing: many calls into caller-owned records leave no memory behind."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from shared import records
from shared.dpram import Dpram, Status

N_CALLS = 20_000


@pytest.fixture
def pair(cfg):
    with Dpram.create(cfg) as pc, Dpram.attach(cfg) as dsp:
        yield pc, dsp


def calls(pc, dsp):
    """One tick's worth of every hot-path call, each checked."""
    fb, fb_out = np.zeros((), records.SERVO_FEEDBACK), np.zeros((), records.SERVO_FEEDBACK)
    dyn, dyn_out = np.zeros((), records.DYNAMICS), np.zeros((), records.DYNAMICS)
    sp, sp_out = np.zeros((), records.SETPOINT), np.zeros((), records.SETPOINT)
    tel, tel_out = np.zeros((), records.TELEMETRY), np.zeros((), records.TELEMETRY)

    def tick(k):
        ok = dsp.feedback.write(fb) == Status.OK
        ok &= pc.feedback.read(fb_out) == Status.OK
        ok &= pc.dynamics.write(dyn) == Status.OK
        ok &= dsp.dynamics.read(dyn_out) == Status.OK
        ok &= pc.setpoints.push(sp) == Status.OK
        ok &= dsp.setpoints.pop(sp_out) == Status.OK
        ok &= dsp.telemetry.write(tel) == Status.OK
        ok &= pc.telemetry.read(tel_out) == Status.OK
        dsp.beat(k)
        return ok
    return tick


def test_many_hot_path_calls_allocate_nothing_that_stays(pair):
    """tracemalloc over N_CALLS ticks: nothing kept, no temporary beyond a few ints.

    Measured here: 184 B kept (the loop's own counters), 400-480 B peak (Python ints above 256
    are made and freed on the way); bounds 1 KiB, about twice that. A hot path that built
    its record views on every call instead of caching them keeps ~4 KiB, peaks ~4.5 KiB."""
    tick = calls(*pair)
    assert all(tick(k) for k in range(100))  # first calls build the cached views
    tracemalloc.start()
    try:
        before, _ = tracemalloc.get_traced_memory()
        tracemalloc.reset_peak()
        failed = 0
        for k in range(N_CALLS):
            failed += not tick(k)
        after, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert failed == 0
    assert after - before < 1024, f"{after - before} B kept over {N_CALLS} ticks"
    assert peak - before < 1024, f"{peak - before} B peak over {N_CALLS} ticks"


def test_hot_path_calls_after_close_still_do_not_raise(cfg):
    pc = Dpram.create(cfg)
    dsp = Dpram.attach(cfg)
    tick = calls(pc, dsp)
    dsp.close()
    pc.close()
    assert tick(1)  # the blocks' memory outlives the segment's name
    assert not dsp.bell.ring() and not pc.bell.wait(0)
