"""The asynchronous model cycle: feedback mailbox -> PcCycle -> dynamics mailbox.

The DSP rings the doorbell after each feedback write; the host loop calls ``on_wake`` then.
A new feedback (``Status.OK``; ``SAME`` is a spurious or merged ring) goes through
``shared.dynamics.PcCycle`` (warm-started FK, X_dot, M, V, G) into a dynamics record stamped
with the feedback's tick, written at once or, with a configured delay, held back until
``release`` finds its time has come (the paper's PC took 2-3 ms) on the cycle's clock (the
wall clock; the lock-step harness's virtual one). A run-log ``sink`` gets each model as it is
written (``sink.dynamics(rec)``, in order). Nothing here raises on the
1 ms path: a failed FK is written as "not valid" (the DSP keeps its last good model).
"""

from __future__ import annotations

import time

import numpy as np

from shared.clock import WallClock
from shared.dpram import Status
from shared.latency import Recorder
from shared.records import DYNAMICS, SERVO_FEEDBACK

_OK = Status.OK


class ModelCycle:
    """One dynamics result per new feedback; ``cycle_ns`` holds read -> write times (ns).

    ``delay_ns`` > 0 queues results (up to ``slots``, the oldest overwritten) and writes each
    when ``release(now_ns)`` runs ``delay_ns`` after its feedback was read (both on
    ``clock``, default the wall clock; ``cycle_ns`` is always wall time). ``sink``: an
    object with ``dynamics(rec)`` (common run-log sink), called after each write.
    """

    def __init__(self, dpram, pc_cycle, delay_ns: int = 0, slots: int = 64, clock=None,
                 sink=None):
        self.dpram, self.pc = dpram, pc_cycle
        self.delay_ns = int(delay_ns)
        self.clock = clock or WallClock()
        self.sink = sink
        self.feedback = np.zeros((), SERVO_FEEDBACK)
        self._l, self._ld = self.feedback["l_m"], self.feedback["l_dot_mps"]
        self._out = np.zeros((), DYNAMICS)
        self._queue = np.zeros(slots, DYNAMICS)
        self._due = np.zeros(slots, np.int64)
        self._views = [self._queue[i:i + 1].reshape(()) for i in range(slots)]
        # A release copies a queued record's bytes into _out (the one record the mailbox
        # writes): a byte copy, 5 x faster than numpy's field by field of a structured one.
        self._queue_bytes = self._queue.view(np.uint8).reshape(slots, DYNAMICS.itemsize)
        self._out_bytes = self._out.reshape(1).view(np.uint8)
        self._head = self._tail = 0
        self.cycle_ns = Recorder()
        self.latest_tick = -1
        self.models = 0          # results computed
        self.written = 0         # results written to the mailbox
        self.invalid = 0         # of which not valid (FK failed)
        self.dropped = 0         # delayed results overwritten before their release

    def on_wake(self) -> bool:
        """Read the feedback; if new, compute and write (or queue) its model. True if new."""
        t0 = time.perf_counter_ns()
        if self.dpram.feedback.read(self.feedback) != _OK:
            return False
        fb = self.feedback
        self.latest_tick = tick = int(fb["tick"])
        if self.delay_ns <= 0:
            self.pc.step_into(self._l, self._ld, self._out, tick)
            self.dpram.dynamics.write(self._out)
            self.cycle_ns.record(time.perf_counter_ns() - t0)
            self._count(self._out)
            self.written += 1
            if self.sink is not None:
                self.sink.dynamics(self._out)
            return True
        due = self.clock.now_ns() + self.delay_ns      # from the read, as real time counts it
        slot = self._head % len(self._views)
        if self._head - self._tail >= len(self._views):
            self._tail += 1
            self.dropped += 1
        rec = self._views[slot]
        self.pc.step_into(self._l, self._ld, rec, tick)
        self._due[slot] = due
        self._head += 1
        self.cycle_ns.record(time.perf_counter_ns() - t0)
        self._count(rec)
        return True

    def _count(self, rec) -> None:
        self.models += 1
        if not rec["valid"]:
            self.invalid += 1

    def next_due_ns(self) -> int | None:
        """When the oldest held-back result is due (the clock's ns), None if none is."""
        if self._tail == self._head:
            return None
        return int(self._due[self._tail % len(self._views)])

    def release(self, now_ns: int) -> int:
        """Write every held-back result whose time has come (in order); how many."""
        n = 0
        while self._tail < self._head:
            slot = self._tail % len(self._views)
            if self._due[slot] > now_ns:
                break
            self._out_bytes[:] = self._queue_bytes[slot]
            self.dpram.dynamics.write(self._out)
            self.written += 1
            if self.sink is not None:
                self.sink.dynamics(self._out)
            self._tail += 1
            n += 1
        return n
