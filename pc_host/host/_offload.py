"""What does not belong on the PC's feeding thread, done on a worker thread of its own.

The feeding thread (doorbell -> model cycle -> FIFO top-up) must never wait on a disk, a
terminal or a network: measured in ``spm run`` on the 2-core VM (docs/pc-host.md, "Riding
through the host"), the run log's one-second chunk writes (640 kB), the dashboard's redraws
and the zenoh puts were the PC's longest waits between two wakes. ``Offload`` runs them in
order on one worker thread; the feeding thread hands over copies and never blocks: when
``capacity`` hand-overs wait, the next is dropped and counted (``dropped``), as the
telemetry ring drops rows rather than block the DSP.

``SinkShell`` is where the host's results go (the run-log sink, zenoh), inline or over an
``Offload``.

The worker is started before the feeding thread asks for a real-time priority, so it keeps
the ordinary one (a thread inherits its creator's). While it runs, the interpreter's switch
interval is ``SWITCH_INTERVAL_S`` (restored at ``close``): a feeding thread woken while the
worker holds the interpreter lock then waits at most that long for it, not CPython's 5 ms.
"""

from __future__ import annotations

import queue
import sys
import threading

import numpy as np

from shared.records import DYNAMICS
from shared.telemetry_codec import encode_batch, encode_status

SWITCH_INTERVAL_S = 0.0005
_STOP = object()


class Offload:
    """One worker thread running ``submit(fn, *args)`` calls in order.

    ``submit`` never blocks: False (and ``dropped`` + 1) when ``capacity`` calls wait.
    ``close(timeout_s)`` runs what waits, joins the worker and re-raises the first exception
    a call raised (after which the worker had stopped calling: ``dropped`` counts the rest).
    """

    def __init__(self, capacity: int = 256, name: str = "spm-pc-offload"):
        if capacity < 1:
            raise ValueError(f"offload: found capacity {capacity!r}, expected >= 1")
        self._queue: queue.Queue = queue.Queue(capacity)
        self.dropped = 0
        self.done = 0
        self.error: BaseException | None = None
        self._switch = sys.getswitchinterval()
        sys.setswitchinterval(SWITCH_INTERVAL_S)
        self._thread = threading.Thread(target=self._work, name=name, daemon=True)
        self._thread.start()

    def submit(self, fn, *args) -> bool:
        if self.error is not None:
            self.dropped += 1
            return False
        try:
            self._queue.put_nowait((fn, args))
        except queue.Full:
            self.dropped += 1
            return False
        return True

    def _work(self) -> None:
        while True:
            item = self._queue.get()
            if item is _STOP:
                return
            if self.error is not None:
                self.dropped += 1
                continue
            fn, args = item
            try:
                fn(*args)
                self.done += 1
            except BaseException as exc:      # noqa: BLE001 - handed back at close
                self.error = exc

    def close(self, timeout_s: float = 30.0) -> None:
        """Run what waits (``timeout_s`` at most), join, re-raise the worker's error."""
        if self._thread.is_alive():
            self._queue.put(_STOP)            # blocks only while the queue is full
            self._thread.join(timeout_s)
        sys.setswitchinterval(self._switch)
        if self._thread.is_alive():
            raise TimeoutError(f"offload worker {self._thread.name}: still busy after "
                               f"{timeout_s:g} s, expected it to finish what was handed over")
        if self.error is not None:
            error, self.error = self.error, None
            raise error


class SinkShell:
    """Where the feeding thread's results go: the run-log ``sink`` (``telemetry``,
    ``dynamics``, ``status`` where it has one) and the zenoh ``publisher`` (``telemetry``,
    ``status`` payloads), inline (``offload`` None: the lock-step harness, deterministic) or
    on ``offload``'s worker (real time).

    Offloaded, the feeding thread's buffers are copied, and the models are gathered (up to
    ``models``) and handed over with the next telemetry batch: one hand-over per drain, not
    one per model. Inline, the sink gets the host's own buffers (it copies what it keeps).
    """

    def __init__(self, sink=None, publisher=None, offload: Offload | None = None,
                 models: int = 256):
        self.sink, self.publisher, self.offload = sink, publisher, offload
        self._sink_status = getattr(sink, "status", None)
        self._models = np.zeros(models, DYNAMICS)
        self._n = 0

    def _call(self, fn, *args) -> None:
        if self.offload is None:
            fn(*args)
        else:
            self.offload.submit(fn, *args)

    def dynamics(self, rec) -> None:
        """One model as written (a 0-d DYNAMICS record, or rows)."""
        if self.sink is None:
            return
        if self.offload is None:
            self.sink.dynamics(rec)
            return
        rows = np.atleast_1d(rec)
        if self._n + rows.size > self._models.size:
            self.flush()
        self._models[self._n:self._n + rows.size] = rows
        self._n += rows.size

    def flush(self) -> None:
        """Hand over the models gathered so far."""
        if self._n:
            self.offload.submit(self.sink.dynamics, self._models[:self._n].copy())
        self._n = 0

    def telemetry(self, rows: np.ndarray, lost: int) -> None:
        """TELEMETRY rows as drained, ``lost``: the ring's count of rows it dropped."""
        self.flush()
        if self.sink is None and self.publisher is None:
            return
        rows = rows if self.offload is None else rows.copy()
        if self.sink is not None:
            self._call(self.sink.telemetry, rows)
        if self.publisher is not None:
            self._call(self._publish, rows, lost)

    def _publish(self, rows: np.ndarray, lost: int) -> None:
        self.publisher.telemetry(encode_batch(rows, lost))

    def status(self, status: dict) -> None:
        """The PC's status dict (to zenoh encoded, to the sink as it is)."""
        if self.publisher is not None or self._sink_status is not None:
            self._call(self._status, status)

    def _status(self, status: dict) -> None:
        if self.publisher is not None:
            self.publisher.status(encode_status(status))
        if self._sink_status is not None:
            self._sink_status(status)
