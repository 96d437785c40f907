"""The last second of ticks, kept in a ring by batches: the same figures as the rows give."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from pc_host.dashboard import TickWindow
from tests.pc_host.dashboard.telemetry_rows import rows


def _reference(all_rows: np.ndarray, size: int) -> dict:
    """The window's figures from every row received, the obvious way."""
    latest = all_rows["feedback"]["tick"][-1]
    inside = all_rows[all_rows["feedback"]["tick"] > latest - size]
    late = np.sort(inside["status"]["lateness_ns"])
    return {"rows": inside.size,
            "p99": late[int(np.ceil(0.99 * (late.size - 1)))],   # "higher" rank
            "max": late.max(),
            "e": np.abs(inside["feedback"]["e_m"]).max(axis=0),
            "u": np.abs(inside["feedback"]["u_n"]).max(axis=0),
            "fifo": inside["status"]["fifo_level"].min()}


@settings(max_examples=60, deadline=None)
@given(size=st.integers(1, 50), batches=st.lists(st.integers(0, 120), min_size=1, max_size=8),
       gap=st.integers(0, 30), seed=st.integers(0, 2**31))
def test_the_window_matches_the_rows_it_covers(size, batches, gap, seed):
    assume(sum(batches) > 0)
    rng = np.random.default_rng(seed)
    w, received, tick = TickWindow(size), [], 0
    for n in batches:
        ticks = tick + np.arange(n)
        ticks[n // 2:] += gap                       # telemetry lost in the middle of a batch
        tick = int(ticks[-1]) + 1 + gap if n else tick
        r = rows(ticks, e_m=rng.normal(0, 1e-4, (n, 6)), u_n=rng.normal(0, 300, (n, 6)),
                 lateness_ns=rng.integers(0, 10**6, n), fifo_level=rng.integers(0, 99, n))
        w.add(r)
        received.append(r)
    ref, s = _reference(np.concatenate(received), size), w.stats()
    assert (s.rows, s.lateness_p99_ns, s.lateness_max_ns, s.fifo_min) == \
        (ref["rows"], ref["p99"], ref["max"], ref["fifo"])
    np.testing.assert_array_equal(s.e_max_m, ref["e"])
    np.testing.assert_array_equal(s.u_peak_n, ref["u"])


def test_rows_older_than_the_window_by_tick_are_left_out_after_a_gap():
    w = TickWindow(1000)
    w.add(rows(np.arange(0, 900), e_m=1e-3, lateness_ns=500_000))
    w.add(rows(np.arange(1500, 1600), e_m=1e-5, lateness_ns=20_000))   # 600 ticks lost
    s = w.stats()
    assert s.rows == 300 + 100          # ticks 600..899 and 1500..1599
    w.add(rows(np.arange(1900, 1950), e_m=1e-6, lateness_ns=1_000))
    s = w.stats()
    assert s.rows == 150 and s.lateness_max_ns == 20_000
    np.testing.assert_allclose(s.e_max_m, 1e-5)


def test_the_start_model_has_no_age_and_an_empty_window_is_zeros():
    w = TickWindow(10)
    assert w.stats().rows == 0 and w.stats().lateness_max_ns == 0
    r = rows(np.arange(5), model_age_ticks=7)
    r["status"]["model_tick"] = -1
    w.add(r)
    assert w.stats().model_age_max_ticks == -1
    with pytest.raises(ValueError, match="found 0 ticks, expected at least 1"):
        TickWindow(0)
