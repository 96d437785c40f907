"""The PC's feeding thread at a real-time priority below the DSP's, for one run.

A PC at SCHED_OTHER beside the SCHED_FIFO DSP on two busy cores was measured starved for
50-100 ms (docs/pc-host.md, "Riding through the host"): SCHED_FIFO at ``[host] rt_priority``
(below ``spm dsp``'s own, default 20) puts it ahead of every ordinary task and behind the
DSP. The feeding thread only: Linux schedules threads, and a worker started before keeps
its ordinary priority (shared.realtime.apply asks for the calling thread). Given back at the
end of the run: what the launcher does next (the report, the figures) is ordinary work.
"""

from __future__ import annotations

import os

from shared.realtime import RealtimeOptions, apply


class FeedingPriority:
    """``with FeedingPriority(priority) as p:`` the calling thread at SCHED_FIFO
    ``priority`` (0: left alone); ``p.refused``: one line when the machine refused it."""

    def __init__(self, priority: int):
        self.priority = int(priority)
        self.refused: list[str] = []
        self._before: tuple[int, int] | None = None

    def __enter__(self) -> FeedingPriority:
        if self.priority > 0:
            self._before = (os.sched_getscheduler(0), os.sched_getparam(0).sched_priority)
            self.refused = apply(RealtimeOptions(priority=self.priority, mlock=False)).refused
        return self

    def __exit__(self, *exc) -> None:
        if self._before is not None and not self.refused:
            policy, prio = self._before
            try:
                os.sched_setscheduler(0, policy, os.sched_param(prio))
            except OSError:     # cannot happen going down; nothing to undo if it does
                pass
