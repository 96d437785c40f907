"""The feeder's look-ahead at its exact boundary: the FIFO holds the setpoints up to and
including the DSP's latest tick + lookahead, not one fewer (a PC stall as long as the
look-ahead must not run it dry), and a full FIFO is retried, not skipped."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from pc_host.host import Feeder, PcHost, RunPlan
from pc_host.trajectory import load_trajectory
from shared.clock import seconds_to_ticks
from shared.config import load_config
from shared.dpram import Status


class ListFifo:
    """A FIFO of ``capacity`` entries that keeps what was pushed (ticks)."""

    def __init__(self, capacity: int = 1 << 20):
        self.capacity, self.ticks = capacity, []

    def push(self, entry) -> Status:
        if len(self.ticks) >= self.capacity:
            return Status.FULL
        self.ticks.append(int(entry["tick"]))
        return Status.OK


def _feeder(config, kin, fifo, tick0: int, lookahead: int) -> Feeder:
    plan = RunPlan(load_trajectory("ptp:x=5mm,T=1"), np.zeros(6), config, kin)
    return Feeder(fifo, plan, kin, config.dsp.period_ns, tick0, lookahead)


def test_top_up_fills_to_the_latest_tick_plus_the_lookahead_exactly(config, kin):
    fifo = ListFifo()
    feeder = _feeder(config, kin, fifo, tick0=1001, lookahead=150)
    assert feeder.top_up(1000) == 150                 # the pre-fill: ticks 1001 .. 1150
    assert fifo.ticks == list(range(1001, 1151))
    assert feeder.top_up(1000) == 0                   # nothing new to be ahead of
    assert feeder.top_up(1001) == 1 and fifo.ticks[-1] == 1001 + 150
    assert feeder.top_up(1040) == 39 and fifo.ticks[-1] == 1040 + 150
    assert np.array_equal(np.diff(fifo.ticks), np.ones(len(fifo.ticks) - 1))


def test_a_full_fifo_is_retried_at_the_next_top_up_and_the_plan_ends_on_its_last_tick(
        config, kin):
    fifo = ListFifo(capacity=10)
    feeder = _feeder(config, kin, fifo, tick0=0, lookahead=150)
    assert feeder.top_up(0) == 10 and feeder.pushed == 10
    fifo.capacity = 1 << 20
    assert feeder.top_up(0) == 141                    # ticks 10 .. 150
    assert fifo.ticks == list(range(0, 151))          # nothing skipped across the full FIFO
    assert feeder.top_up(10 ** 9) == feeder.total - 151 and feeder.done
    assert fifo.ticks[-1] == feeder.last_tick == feeder.total - 1


def test_the_hosts_lookahead_is_its_configured_time_in_ticks_capped_below_the_capacity(kin):
    for capacity, want in ((256, None), (64, 63)):
        config = load_config(None, [f"dpram.fifo_capacity={capacity}"])
        host = PcHost(config, load_trajectory("ptp:x=5mm,T=1"))
        host.dpram = SimpleNamespace(setpoints=ListFifo(capacity))
        plan = RunPlan(host.trajectory, np.zeros(6), config, kin)
        feeder = host._feeder(plan, 500)
        expected = want or seconds_to_ticks(config.host.lookahead_s, config.dsp.period_ns)
        assert feeder.lookahead == expected and feeder.tick0 == 501
        assert feeder.top_up(500) == expected


def test_the_run_ends_inside_the_final_hold_with_the_lookahead_left_in_the_fifo(config, kin):
    """The STOP is sent from ``end_tick``: the final hold's setpoints still in the FIFO, as
    many as the look-ahead (what a PC may lose its CPU for), so that a late STOP never finds
    the FIFO dry; never before the hold (the platform still moving)."""
    settle = seconds_to_ticks(config.host.settle_s, config.dsp.period_ns)
    for lookahead in (50, settle - 1, settle, 2 * settle):
        feeder = _feeder(config, kin, ListFifo(), tick0=1000, lookahead=lookahead)
        hold_first = 1000 + seconds_to_ticks(feeder.plan.final_hold_s(), config.dsp.period_ns)
        span = feeder.last_tick - hold_first + 1                # both ends' setpoints
        assert span == settle + 1                               # the hold: settle_s long
        end = feeder.end_tick
        assert end >= hold_first                                # never while moving
        assert feeder.last_tick - end + 1 == min(lookahead, span)   # the margin left
        # the feeder is done by then: everything up to the end is in the FIFO
        feeder.top_up(end)
        assert feeder.done


def test_a_plan_without_a_final_hold_ends_a_few_ticks_before_its_last(config, kin):
    from pc_host.host._feed import END_TICKS

    feeder = _feeder(config, kin, ListFifo(), tick0=0, lookahead=150)
    feeder.plan = SimpleNamespace(final_hold_s=lambda: None)
    assert feeder.end_tick == feeder.last_tick - END_TICKS
    feeder.lookahead = 20
    assert feeder.end_tick == feeder.last_tick - 10
