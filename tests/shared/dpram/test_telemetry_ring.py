"""The telemetry ring: every record read in order, every record overwritten counted."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from shared import records
from shared.dpram import Dpram, Status

CAP = 64


def telemetry(n: int, rec: np.ndarray) -> np.ndarray:
    rec["feedback"]["tick"] = n
    rec["setpoint"]["tick"] = n - 3
    rec["u_request_n"] = n * 0.5
    return rec


@pytest.fixture
def ring(cfg):
    with Dpram.create(cfg) as pc, Dpram.attach(cfg) as dsp:
        yield dsp.telemetry, pc.telemetry


def test_records_read_in_order_and_then_empty(ring):
    writer, reader = ring
    rec, out = np.zeros((), records.TELEMETRY), np.zeros((), records.TELEMETRY)
    for n in range(10):
        assert writer.write(telemetry(n, rec)) == Status.OK
    for n in range(10):
        assert reader.read(out) == Status.OK
        assert out.tobytes() == telemetry(n, rec).tobytes()
    assert reader.read(out) == Status.EMPTY
    assert (reader.lost, reader.lag(), writer.written()) == (0, 0, 10)


def test_a_slow_reader_loses_the_oldest_records_and_counts_each(ring):
    """1000 records written in bursts of 150 through 64 slots, read 20 after each burst:
    every burst overwrites what was not read; read + lost must be every record written,
    and the records read must be the newest ones, in order."""
    writer, reader = ring
    rec, out = np.zeros((), records.TELEMETRY), np.zeros((), records.TELEMETRY)
    ticks: list[int] = []
    n = 0
    for _ in range(1000 // 150 + 1):
        for _ in range(150):
            writer.write(telemetry(n, rec))
            n += 1
        for _ in range(20):
            assert reader.read(out) == Status.OK
            ticks.append(int(out["feedback"]["tick"]))
    while reader.read(out) == Status.OK:
        ticks.append(int(out["feedback"]["tick"]))
    assert ticks == sorted(set(ticks))
    assert len(ticks) + reader.lost == n
    # After each burst the reader resumes at the oldest record still in the ring.
    assert ticks[0] == 150 - CAP and ticks[20] == 300 - CAP
    assert reader.torn == 0


def test_drain_fills_the_rows_of_a_batch(ring):
    writer, reader = ring
    rec = np.zeros((), records.TELEMETRY)
    batch = np.zeros(16, records.TELEMETRY)
    for n in range(40):
        writer.write(telemetry(n, rec))
    assert reader.drain(batch) == 16
    assert list(batch["feedback"]["tick"]) == list(range(16))
    assert reader.drain(batch) == 16 and reader.drain(batch) == 8
    assert batch["feedback"]["tick"][7] == 39 and reader.drain(batch) == 0
    assert reader.drain(np.zeros(4, records.SETPOINT)) == -1


def test_a_slot_being_rewritten_is_lost_not_read(ring):
    """The writer has begun record n + CAP in record n's slot (seq odd, count not yet moved):
    the reader counts n lost and reads n + 1, never n's slot."""
    writer, reader = ring
    rec, out = np.zeros((), records.TELEMETRY), np.zeros((), records.TELEMETRY)
    for n in range(CAP):
        writer.write(telemetry(n, rec))
    writer._slots[0][0][0] = 2 * CAP + 1
    assert reader.read(out) == Status.OK
    assert (int(out["feedback"]["tick"]), reader.lost) == (1, 1)


def test_a_new_reader_starts_at_the_oldest_record_kept(cfg):
    with Dpram.create(cfg) as pc, Dpram.attach(cfg) as dsp:
        rec, out = np.zeros((), records.TELEMETRY), np.zeros((), records.TELEMETRY)
        for n in range(100):
            dsp.telemetry.write(telemetry(n, rec))
        late = Dpram.attach(cfg, pc.side)  # same process: a second PC-side view
        try:
            assert late.telemetry.read(out) == Status.OK
            assert out["feedback"]["tick"] == 100 - CAP
        finally:
            late.close()


# Each example creates and removes its own segment under the fixture's name.
@settings(max_examples=60, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(bursts=st.lists(st.tuples(st.integers(0, 200), st.integers(0, 100)), max_size=12))
def test_read_plus_lost_plus_waiting_is_every_record_written(cfg, bursts):
    """Any interleaving of write bursts and read bursts: the records read increase by one
    except across a loss, whose size is the gap; nothing is read twice or invented."""
    with Dpram.create(cfg) as pc, Dpram.attach(cfg) as dsp:
        rec, out = np.zeros((), records.TELEMETRY), np.zeros((), records.TELEMETRY)
        written = read = 0
        last = -1
        for n_write, n_read in bursts:
            for _ in range(n_write):
                dsp.telemetry.write(telemetry(written, rec))
                written += 1
            for _ in range(n_read):
                lost_before = pc.telemetry.lost
                if pc.telemetry.read(out) != Status.OK:
                    assert pc.telemetry.lag() == 0
                    break
                tick = int(out["feedback"]["tick"])
                assert tick == last + 1 + pc.telemetry.lost - lost_before
                assert tick >= written - CAP
                last = tick
                read += 1
        assert read + pc.telemetry.lost + pc.telemetry.lag() == written
