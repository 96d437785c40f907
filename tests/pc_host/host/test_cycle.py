"""The model cycle's hold-back option and the histogram helper (no DSP needed)."""

from __future__ import annotations

import numpy as np
from numpy.lib.recfunctions import repack_fields

from pc_host.host import ModelCycle
from shared.clock import VirtualClock
from shared.config import load_config
from shared.dpram import Status
from shared.dynamics import PcCycle


class _Feedback:
    """A feedback mailbox with one new record per ``publish``."""

    def __init__(self, l_m):
        self.l_m, self.tick, self.seen = l_m, -1, -1

    def publish(self, tick):
        self.tick = tick

    def read(self, out):
        if self.tick == self.seen:
            return Status.SAME
        self.seen = self.tick
        out["tick"], out["l_m"], out["l_dot_mps"] = self.tick, self.l_m, 0.0
        return Status.OK


class _Dynamics:
    def __init__(self):
        self.written = []

    def write(self, rec):
        self.written.append(rec.copy())
        return Status.OK


class _Dpram:
    def __init__(self, l_m):
        self.feedback, self.dynamics = _Feedback(l_m), _Dynamics()


def test_results_are_held_back_by_the_delay_and_released_in_order(kin):
    config = load_config()
    dp = _Dpram(kin.leg_lengths(np.array([0.01, 0, 0, 0, 0, 0])))
    cycle = ModelCycle(dp, PcCycle(config.machine, config.kinematics), delay_ns=2_000_000)
    for tick in range(3):
        dp.feedback.publish(tick)
        assert cycle.on_wake()
    assert not cycle.on_wake()                  # SAME: nothing new, nothing computed
    assert dp.dynamics.written == []            # held back
    due = cycle.next_due_ns()
    assert cycle.release(due - 1) == 0
    assert cycle.release(due) == 1 and [int(r["tick"]) for r in dp.dynamics.written] == [0]
    assert cycle.release(due + 10**9) == 2
    assert [int(r["tick"]) for r in dp.dynamics.written] == [0, 1, 2]
    assert all(r["valid"] for r in dp.dynamics.written)
    assert np.allclose(dp.dynamics.written[0]["pose_m_rad"], [0.01, 0, 0, 0, 0, 0], atol=1e-9)
    assert cycle.next_due_ns() is None and cycle.models == 3


def test_without_delay_each_new_feedback_is_written_at_once(kin):
    config = load_config()
    dp = _Dpram(kin.leg_lengths(np.zeros(6)))
    cycle = ModelCycle(dp, PcCycle(config.machine, config.kinematics))
    dp.feedback.publish(7)
    assert cycle.on_wake() and int(dp.dynamics.written[-1]["tick"]) == 7
    assert cycle.cycle_ns.count == 1


class _Sink:
    def __init__(self):
        self.rows = []

    def dynamics(self, rows):
        self.rows.append(np.array(rows, copy=True))


def test_the_hold_back_counts_on_the_cycles_clock_and_the_sink_gets_what_is_written(kin):
    config = load_config()
    dp, clock, sink = _Dpram(kin.leg_lengths(np.zeros(6))), VirtualClock(5_000_000), _Sink()
    cycle = ModelCycle(dp, PcCycle(config.machine, config.kinematics), delay_ns=1_000_000,
                       clock=clock, sink=sink)
    for tick in range(3):
        dp.feedback.publish(tick)
        assert cycle.on_wake()
        clock.advance(1_000_000)
        assert cycle.release(clock.now_ns()) == 1       # each due one virtual ms later
    assert cycle.next_due_ns() is None
    assert [int(r["tick"]) for r in sink.rows] == [0, 1, 2] and cycle.written == 3
    fields = [repack_fields(r).tobytes() for r in sink.rows]      # not the padding
    assert fields == [repack_fields(r).tobytes() for r in dp.dynamics.written]
    dp.feedback.publish(3)
    assert cycle.on_wake() and cycle.next_due_ns() == clock.now_ns() + 1_000_000
    assert cycle.written == 3 and len(sink.rows) == 3   # held back: not yet written
