"""The latency histogram both processes use: quantiles within its 3 significant digits."""

from __future__ import annotations

import numpy as np

from shared.latency import Quantiles, new_histogram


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
