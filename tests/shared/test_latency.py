"""The latency histogram both processes use: quantiles within its 3 significant digits."""

from __future__ import annotations

import numpy as np

from shared.clock import VirtualClock
from shared.latency import Quantiles, measure_floor, new_histogram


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
