"""One run-log sink (docs: the sink interface, pc_host.runlog) feeding several."""

from __future__ import annotations

import numpy as np


class Tee:
    """Hands every batch to each sink in turn, in the order given: e.g. the run log first
    (nothing lost), then the dashboard. ``status(dict)`` goes to the sinks that take it."""

    def __init__(self, *sinks):
        self.sinks = [s for s in sinks if s is not None]
        self._status = [s for s in self.sinks if hasattr(s, "status")]

    def telemetry(self, rows: np.ndarray) -> None:
        for s in self.sinks:
            s.telemetry(rows)

    def dynamics(self, rows: np.ndarray) -> None:
        for s in self.sinks:
            s.dynamics(rows)

    def status(self, status: dict) -> None:
        for s in self._status:
            s.status(status)
