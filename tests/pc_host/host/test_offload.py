"""The feeding thread's hand-over to a worker: in order, never blocking (dropped and counted
when full), a worker's error raised at close; the sink shell's copies and gathered models."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from pc_host.host._offload import Offload, SinkShell
from shared.records import DYNAMICS, TELEMETRY


def test_calls_run_in_order_on_another_thread():
    seen, threads = [], set()
    off = Offload(capacity=1000)
    for k in range(500):
        assert off.submit(lambda k=k: (seen.append(k), threads.add(threading.get_ident())))
    off.close()
    assert seen == list(range(500)) and off.dropped == 0 and off.done == 500
    assert threading.get_ident() not in threads


def test_a_full_queue_drops_and_counts_instead_of_blocking():
    gate = threading.Event()
    off = Offload(capacity=3)
    try:
        assert off.submit(gate.wait, 30)          # the worker is stuck in this one
        accepted = sum(off.submit(lambda: None) for _ in range(10))
        assert accepted <= 4 and off.dropped == 10 - accepted >= 6
    finally:
        gate.set()
        off.close()


def test_the_workers_first_error_is_raised_at_close_and_the_rest_dropped():
    def boom():
        raise OSError(28, "No space left on device")
    off = Offload()
    off.submit(boom)
    after = [off.submit(lambda: None) for _ in range(3)]
    with pytest.raises(OSError, match="No space left"):
        off.close()
    assert off.done == 0 and off.dropped == len(after)


class _Sink:
    def __init__(self):
        self.tel, self.dyn, self.statuses = [], [], []

    def telemetry(self, rows):
        self.tel.append(rows)

    def dynamics(self, rows):
        self.dyn.append(np.atleast_1d(rows).copy())

    def status(self, status):
        self.statuses.append(status)


def test_offloaded_the_sink_gets_copies_and_the_models_gathered_per_batch():
    sink, off = _Sink(), Offload()
    shell = SinkShell(sink, offload=off)
    rec, rows = np.zeros((), DYNAMICS), np.zeros(5, TELEMETRY)
    for k in range(7):
        rec["tick"] = k
        shell.dynamics(rec)                       # the host's own record, reused
    rows["feedback"]["tick"] = np.arange(5)
    shell.telemetry(rows, 0)
    rows["feedback"]["tick"] = -1                 # the host's buffer, reused for the next drain
    shell.status({"state": "running"})
    shell.flush()
    off.close()
    assert len(sink.dyn) == 1 and sink.dyn[0]["tick"].tolist() == list(range(7))
    assert sink.tel[0]["feedback"]["tick"].tolist() == list(range(5))
    assert sink.statuses == [{"state": "running"}]


def test_inline_the_sink_is_called_at_once_with_the_hosts_buffers():
    sink = _Sink()
    shell = SinkShell(sink)
    rows = np.zeros(3, TELEMETRY)
    shell.telemetry(rows, 0)
    assert sink.tel[0] is rows
