"""The latency histogram both processes use: quantiles within its 3 significant digits, and
the compiled recorder that counts exactly as hdrh does."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest
from hdrh.histogram import HdrHistogram
from hypothesis import given, settings
from hypothesis import strategies as st

from dsp_node._timing import LoopTiming
from shared.clock import VirtualClock
from shared.latency import (
    COUNTS,
    COUNTS_LEN,
    HIGHEST,
    SUB_BUCKET_BITS,
    Quantiles,
    Recorder,
    measure_floor,
    new_histogram,
    new_rows,
    record_all,
    record_pair_into,
)


def test_quantiles_of_an_empty_and_a_filled_histogram():
    h = new_histogram()
    assert Quantiles.of(h) == Quantiles(0, 0, 0, 0, 0)
    values = np.arange(1, 10_001) * 1000            # 1 us .. 10 ms, uniform
    for v in values:
        h.record_value(int(v))
    q = Quantiles.of(h)
    assert q.count == values.size and abs(q.max - values[-1]) <= 1e-3 * values[-1]
    for got, p in ((q.p50, 50.0), (q.p99, 99.0), (q.p999, 99.9)):
        exact = np.percentile(values, p)
        assert abs(got - exact) <= 2e-3 * exact       # 3 significant digits
    assert q.as_dict() == {"count": q.count, "p50": q.p50, "p99": q.p99, "max": q.max}
    assert q.line("lateness") == (f"lateness  p50 {q.p50 / 1000:8.1f} us  p99 {q.p99 / 1000:8.1f} us  "
                                  f"p99.9 {q.p999 / 1000:8.1f} us  max {q.max / 1000:9.1f} us")


class _StallingClock(VirtualClock):
    """Virtual time with host stalls: the wake-ups listed in ``stalls`` ({wake-up index:
    ns late}) come that late."""

    def __init__(self, stalls: dict[int, int]):
        super().__init__()
        self.stalls, self.wakeups = stalls, 0

    def sleep_until_ns(self, deadline_ns: int) -> int:
        late = super().sleep_until_ns(deadline_ns)
        extra = self.stalls.get(self.wakeups, 0)
        self.wakeups += 1
        self.advance(extra)
        return late + extra


def test_the_floor_of_a_punctual_machine_is_empty():
    f = measure_floor(0.5, 1_000_000, VirtualClock())
    assert f.ticks == 500 and f.overruns == 0 and f.gaps_1ms == f.gaps_10ms == 0
    assert f.lateness.count == 500 and f.lateness.max == 1     # recorded as 1 ns at least


def test_the_floor_counts_gaps_and_the_deadlines_they_skip():
    # wake-up 10 comes 0.4 ms late (no deadline missed), 20 comes 2.5 ms late (2 skipped),
    # 30 comes 12 ms late (12 skipped)
    f = measure_floor(0.1, 1_000_000, _StallingClock({10: 400_000, 20: 2_500_000,
                                                      30: 12_000_000}))
    assert f.ticks == 100
    assert f.overruns == 2 + 12
    assert (f.gaps_1ms, f.gaps_10ms) == (2, 1)
    assert 12_000_000 <= f.lateness.max <= 12_020_000            # 3 significant digits
    d = f.as_dict()
    assert d["overruns"] == 14 and d["gaps_over_10ms"] == 1 and d["lateness_ns"]["count"] == 100
    assert "14 deadlines missed" in f.line()


# ---- the compiled recorder against hdrh -------------------------------------------------

def _values(seed: int, n: int) -> np.ndarray:
    """Log-uniform from 1 ns to 100 s (past the 60 s top), with 0, negatives, the top and
    the bucket edges mixed in."""
    rng = np.random.default_rng(seed)
    v = np.exp(rng.uniform(0.0, np.log(1e11), n)).astype(np.int64)
    edges = np.array([-2**63, -5, -1, 0, 1, 2, 1023, 1024, 2047, 2048, 2049, 4095, 4096,
                      HIGHEST - 1, HIGHEST, HIGHEST + 1, 2**36, 2**40, 2**63 - 1], np.int64)
    return np.concatenate([v, edges, rng.integers(-1000, 3000, n // 10)])


def _reference(values) -> HdrHistogram:
    """hdrh recording the same values, clamped as the recorder does."""
    h = new_histogram()
    for v in values.tolist():
        assert h.record_value(min(max(v, 1), HIGHEST))
    return h


def _same(got: HdrHistogram, want: HdrHistogram, percentiles: bool = True) -> None:
    """``got`` counts as ``want``: counts, total, extremes, and (``percentiles``) hdrh's
    percentiles of both. The percentiles are hdrh's function of what is compared before (all
    histogram_of sets); each walks the 27648 counters in Python (~5 ms), so the property
    test, 200 examples, leaves them to the cases here that check them."""
    assert np.array_equal(np.ctypeslib.as_array(got.counts), np.ctypeslib.as_array(want.counts))
    assert (got.get_total_count(), got.min_value, got.max_value) == \
        (want.get_total_count(), want.min_value, want.max_value)
    assert (got.get_min_value(), got.get_max_value()) == (want.get_min_value(),
                                                          want.get_max_value())
    if not percentiles:
        return
    assert Quantiles.of(got) == Quantiles.of(want)
    for q in (0.0, 1.0, 25.0, 50.0, 90.0, 99.0, 99.9, 99.99, 100.0):
        assert got.get_value_at_percentile(q) == want.get_value_at_percentile(q)


def test_the_layout_is_hdrhs():
    h = new_histogram()
    assert (h.counts_len, h.unit_magnitude, h.sub_bucket_half_count_magnitude) == \
        (COUNTS_LEN, 0, SUB_BUCKET_BITS - 1)
    assert h.sub_bucket_count == 1 << SUB_BUCKET_BITS


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_recorder_counts_exactly_as_hdrh(seed):
    values = _values(seed, 20_000)
    r = Recorder()
    for v in values.tolist():
        r.record(v)
    want = _reference(values)
    # the row itself is hdrh's counts array, index for index
    assert r.row[COUNTS:].tolist() == list(want.counts)
    assert r.count == values.size
    _same(r.histogram(), want)
    assert Quantiles.of(r) == Quantiles.of(want)


# Any int64, the bins' edges (powers of two and their neighbours) weighted in.
_INT64 = st.one_of(st.integers(-2**63, 2**63 - 1), st.integers(-3, 2 * HIGHEST),
                   st.builds(lambda k, d: (1 << k) + d, st.integers(0, 36), st.integers(-2, 2)))


@settings(max_examples=200, deadline=None)
@given(st.lists(_INT64, min_size=1, max_size=50))
def test_any_values_count_as_in_hdrh(values):
    r = Recorder()
    for v in values:
        r.record(v)
    _same(r.histogram(), _reference(np.array(values, np.int64)), percentiles=False)


def test_a_histogram_of_another_layout_is_refused(monkeypatch):
    import shared.latency as latency

    monkeypatch.setattr(latency, "new_histogram", lambda: HdrHistogram(1, 10**6, 3))
    with pytest.raises(RuntimeError, match=r"hdrh's counts array is uint64\(11264,\): "
                                           r"expected 27648 64-bit counters"):
        Recorder().histogram()


def test_an_empty_recorder_reads_as_an_empty_histogram():
    r = Recorder()
    _same(r.histogram(), new_histogram())
    assert Quantiles.of(r) == Quantiles(0, 0, 0, 0, 0)


def test_one_value_reads_back_with_its_raw_extremes():
    r = Recorder()
    r.record(1_234_567)          # inside a bin 1024 ns wide: min and max stay raw
    h = r.histogram()
    assert (h.min_value, h.max_value) == (1_234_567, 1_234_567)
    _same(h, _reference(np.array([1_234_567])))


def test_two_at_once_is_two_single_records():
    values = _values(3, 5000)
    a, b = values, values[::-1].copy()
    rows, ra, rb = new_rows(2), Recorder(), Recorder()
    for x, y in zip(a.tolist(), b.tolist()):
        record_pair_into(rows, x, y)
        ra.record(x)
        rb.record(y)
    assert np.array_equal(rows[0], ra.row) and np.array_equal(rows[1], rb.row)


def test_recording_allocates_nothing():
    r, rows = Recorder(), new_rows(2)
    values = _values(4, 10_000).tolist()

    def run(vs):
        for v in vs:
            r.record(v)
            record_pair_into(rows, v, v)

    tracemalloc.start()
    try:
        run(values[:100])                       # the frame and the dispatch warmed
        before, _ = tracemalloc.get_traced_memory()
        tracemalloc.reset_peak()
        run(values)
        after, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    # One object kept (or alive at once) per record would be >= 10 000 x 32 bytes; what is
    # seen (0-100 bytes) is the interpreter's own, the same for 100 records as for 10 000.
    assert after - before < 1024 and peak - before < 1024, (after - before, peak - before)
    assert r.count == len(values) + 100


def test_the_loop_timing_records_both_values_and_counts_ticks():
    t = LoopTiming()
    late, comp = _values(5, 3000)[-3000:], _values(6, 3000)[-3000:]   # edges included
    for x, y in zip(late.tolist(), comp.tolist()):
        t.record(x, y)
    assert t.ticks == 3000
    _same(t.lateness, _reference(late))
    _same(t.compute, _reference(comp))
    assert "3000 ticks served" in t.summary()


def test_record_all_fills_as_one_record_a_value():
    values = np.clip(_values(7, 5000), 0, None)
    h = new_histogram()
    record_all(h, values)
    want = new_histogram()
    for v in values.tolist():
        want.record_value(min(v, HIGHEST))
    _same(h, want)
    h = new_histogram()
    record_all(h, np.array([-3, 0, 7]))           # negatives count as 0
    assert list(h.counts[:8]) == [2, 0, 0, 0, 0, 0, 0, 1]
