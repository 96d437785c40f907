"""``spm monitor``'s zenoh side: the telemetry, the PC's status and its liveliness, polled.

Every subscription hands its samples to a bounded ``RingChannel`` that zenoh fills from its
own threads and that the main thread drains with ``try_recv``: no Python callback runs on a
zenoh thread (so nothing calls zenoh from inside one), and a monitor that falls behind loses
the oldest batches (counted as missing ticks by the dashboard), never blocks the publisher.

Presence is the PC's liveliness token ``spm/<instance>/pc/alive``: a liveliness subscriber
(declared first, so that nothing is missed) and one liveliness get for the tokens already
there. A token that goes (the PC closed its session, or its process died: zenoh notices the
lost connection) is a disappearance.
"""

from __future__ import annotations

from dataclasses import dataclass

from pc_host.host._zenoh import close_session, keys, loopback_endpoint, open_session
from shared.errors import StartupError
from shared.records import TELEMETRY
from shared.telemetry_codec import decode_batch, decode_status

TELEMETRY_QUEUE = 64        # batches (about 3 s of the PC's 50 ms batches)
STATUS_QUEUE = 8
ALIVE_QUEUE = 64
_POLL_LIMIT = 1000          # samples taken per channel per poll: a poll is bounded


@dataclass
class MonitorCounts:
    """What the monitor received: batches, rows, statuses, batches refused (with the last
    reason), appearances and disappearances of the emulator."""

    batches: int = 0
    rows: int = 0
    statuses: int = 0
    refused: int = 0
    refused_why: str = ""
    appeared: int = 0
    vanished: int = 0


class Monitor:
    """Subscribes an instance's keys on a connecting session; ``poll(state)`` feeds what
    arrived to a ``DashboardState`` and returns the presence changes as lines.

    port: the loopback port (``[telemetry] port``), where the PC listens (a peer);
    router: ``tcp/HOST:PORT`` of a zenohd router instead, the PC connecting to it too
    (docs/monitor.md). StartupError when the router is not there (a client needs it at
    open; a peer on loopback waits for the PC and retries)."""

    def __init__(self, instance: str, port: int, router: str | None = None):
        import zenoh
        self.keys = keys(instance)
        self.where = router or loopback_endpoint(port)
        self.counts = MonitorCounts()
        self.alive: set[str] = set()
        self.lost = 0
        try:
            self.session = open_session(port, "connect", router)
        except zenoh.ZError as e:
            raise StartupError(f"no zenoh router at {router}: {e}") from None
        self._subs = []
        try:
            ring = zenoh.handlers.RingChannel
            self._alive = self.session.liveliness().declare_subscriber(
                self.keys["alive"], ring(ALIVE_QUEUE))
            self._telemetry = self.session.declare_subscriber(self.keys["telemetry"],
                                                              ring(TELEMETRY_QUEUE))
            self._status = self.session.declare_subscriber(self.keys["status"],
                                                           ring(STATUS_QUEUE))
            self._subs = [self._alive, self._telemetry, self._status]
        except BaseException:
            close_session(self.session)
            raise
        self._put = zenoh.SampleKind.PUT

    def present_now(self, timeout_s: float = 1.0) -> bool:
        """Ask for the tokens alive now (a liveliness get, at most ``timeout_s``)."""
        for reply in self.session.liveliness().get(self.keys["alive"], timeout=timeout_s):
            if reply.ok is not None:
                self.alive.add(str(reply.ok.key_expr))
        return bool(self.alive)

    def poll(self, state) -> list[str]:
        """Feed what arrived to ``state``; the presence changes since the last poll."""
        events = []
        for sample in _take(self._alive):
            was = bool(self.alive)
            key = str(sample.key_expr)
            if sample.kind == self._put:
                self.alive.add(key)
            else:
                self.alive.discard(key)
            if bool(self.alive) != was:
                events.append(f"emulator {'appeared' if self.alive else 'vanished'} ({key})")
                if self.alive:
                    self.counts.appeared += 1
                else:
                    self.counts.vanished += 1
        state.set_presence(bool(self.alive))
        c = self.counts
        for sample in _take(self._telemetry):
            try:
                rows, lost = decode_batch(sample.payload.to_bytes())
                if rows.dtype != TELEMETRY:
                    raise ValueError(f"telemetry batch: found {rows.dtype}, expected TELEMETRY")
            except (ValueError, KeyError, TypeError) as e:
                # another build's layout, or not ours: counted and named, never fatal
                c.refused += 1
                c.refused_why = str(e)
                continue
            c.batches += 1
            c.rows += rows.size
            self.lost = lost
            state.telemetry(rows)
        if c.batches:
            state.pc_status(state.status, self.lost)    # the ring's count, between statuses
        for sample in _take(self._status):
            try:
                status = decode_status(sample.payload.to_bytes())
            except ValueError as e:
                c.refused += 1
                c.refused_why = f"status: {e}"
                continue
            if isinstance(status, dict):
                c.statuses += 1
                state.pc_status(status, self.lost)
        return events

    def close(self) -> None:
        for sub in self._subs:
            try:
                sub.undeclare()
            except Exception:   # noqa: BLE001 - already gone with a broken session
                pass
        close_session(self.session)

    def __enter__(self) -> Monitor:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _take(sub) -> list:
    """What the subscriber's channel holds now, at most _POLL_LIMIT samples."""
    out = []
    for _ in range(_POLL_LIMIT):
        sample = sub.try_recv()
        if sample is None:
            break
        out.append(sample)
    return out
