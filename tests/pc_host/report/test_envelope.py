"""The figures' decimation: every sample inside its bucket's [min, max], both attained, so
no peak is lost and none is invented; short series untouched."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from pc_host.report._envelope import Envelope, envelope

_VALUES = st.one_of(st.floats(-1e6, 1e6), st.just(float("nan")))


def _buckets(n: int, buckets: int) -> list[tuple[int, int]]:
    """The runs of samples envelope groups, found again from its rule (equal counts)."""
    starts = sorted(set(np.linspace(0, n, buckets + 1).astype(int)[:-1].tolist()))
    return list(zip(starts, starts[1:] + [n]))


@settings(max_examples=200, deadline=None)
@given(n=st.integers(1, 400), cols=st.integers(1, 3), buckets=st.integers(1, 40),
       data=st.data())
def test_every_sample_lies_within_its_buckets_min_and_max_and_both_are_attained(
        n, cols, buckets, data):
    y = data.draw(arrays(float, (n, cols), elements=_VALUES))
    t = np.cumsum(data.draw(arrays(float, n, elements=st.floats(1e-3, 1.0))))
    te, ye = envelope(t, y, buckets=buckets)
    if n <= 2 * buckets:
        assert te is t and ye is y               # short: drawn as it is
        return
    spans = _buckets(n, buckets)
    assert len(te) == len(ye) == 2 * len(spans) <= 2 * buckets
    for b, (a, z) in enumerate(spans):
        lo, hi, part = ye[2 * b], ye[2 * b + 1], y[a:z]
        assert t[a] <= te[2 * b] == te[2 * b + 1] <= t[z - 1]    # drawn inside its run
        for j in range(cols):
            finite = part[:, j][~np.isnan(part[:, j])]
            if not len(finite):
                assert np.isnan(lo[j]) and np.isnan(hi[j])      # a gap, not a zero
                continue
            assert lo[j] == finite.min() and hi[j] == finite.max()


def test_a_one_tick_spike_in_an_hour_survives_the_decimation():
    n = 3_600_000
    y = np.zeros(n)
    y[1_234_567], y[2_345_678] = 5.0, -7.0
    te, ye = envelope(np.arange(n) * 1e-3, y)
    assert len(ye) <= 3000 and ye.max() == 5.0 and ye.min() == -7.0
    assert abs(te[np.argmax(ye)] - 1234.567) < n * 1e-3 / 1500     # within its bucket


@settings(max_examples=200, deadline=None)
@given(n=st.integers(1, 400), buckets=st.integers(1, 40), data=st.data())
def test_added_in_chunks_anywhere_the_envelope_is_the_same_bit_for_bit(n, buckets, data):
    """Chunk boundaries at awkward places (inside a run, on its first or last sample, runs
    of one sample, empty chunks) change nothing."""
    y = data.draw(arrays(float, (n, 2), elements=_VALUES))
    t = np.arange(n) * 1e-3
    cuts = sorted(data.draw(st.lists(st.integers(0, n), max_size=12)))
    env = Envelope(n, buckets, (2,))
    for a, b in zip([0, *cuts], [*cuts, n]):
        env.add(t[a:b], y[a:b])
    te, ye = env.result()
    t1, y1 = envelope(t, y, buckets=buckets)
    np.testing.assert_array_equal(te, t1)
    np.testing.assert_array_equal(ye, y1)
