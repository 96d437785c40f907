"""The feeding thread's real-time priority: asked for the run, given back after it."""

from __future__ import annotations

import os

import pytest

from pc_host.host._priority import FeedingPriority


def test_zero_leaves_the_scheduler_alone():
    before = os.sched_getscheduler(0)
    with FeedingPriority(0) as p:
        assert os.sched_getscheduler(0) == before and p.refused == []
    assert os.sched_getscheduler(0) == before


def test_the_priority_is_given_back_after_the_run_or_refused_in_one_line():
    before = (os.sched_getscheduler(0), os.sched_getparam(0).sched_priority)
    with FeedingPriority(3) as p:
        if p.refused:                     # no privilege here: one line, nothing changed
            assert len(p.refused) == 1 and "SCHED_FIFO 3" in p.refused[0]
            assert os.sched_getscheduler(0) == before[0]
        else:
            assert os.sched_getscheduler(0) == os.SCHED_FIFO
            assert os.sched_getparam(0).sched_priority == 3
    assert (os.sched_getscheduler(0), os.sched_getparam(0).sched_priority) == before


@pytest.mark.parametrize("bad", [-1, 99])
def test_a_priority_out_of_range_is_refused_by_the_config(bad):
    from shared.config import load_config
    from shared.errors import ConfigError
    with pytest.raises(ConfigError, match="host.rt_priority"):
        load_config(None, [f"host.rt_priority={bad}"])
