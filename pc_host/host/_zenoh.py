"""Zenoh publishing of the PC: telemetry batches, its status, a liveliness token.

Every session is loopback only: multicast and gossip scouting off, one endpoint
``tcp/127.0.0.1:<port>`` to listen on (or connect to), never another address. Open it only
after any fork (a session does not survive ``fork``), and never call zenoh from inside one of
its callbacks.
"""

from __future__ import annotations

import json

from shared.config._host import LOOPBACK


def keys(instance: str) -> dict[str, str]:
    """The key expressions of an instance."""
    root = f"spm/{instance}"
    return {"telemetry": f"{root}/dsp/telemetry", "status": f"{root}/pc/status",
            "alive": f"{root}/pc/alive"}


def loopback_config(port: int, role: str = "listen"):
    """A zenoh.Config of a peer that listens on (role "listen") or connects to (role
    "connect") ``tcp/127.0.0.1:<port>`` and nothing else."""
    import zenoh
    c = zenoh.Config()
    endpoint = json.dumps([f"tcp/{LOOPBACK}:{int(port)}"])
    c.insert_json5("mode", '"peer"')
    c.insert_json5("scouting/multicast/enabled", "false")
    c.insert_json5("scouting/gossip/enabled", "false")
    # Zenoh 1.x's shared-memory transport leaves a /dev/shm/<n>.zenoh file behind every
    # process that opened a session; over loopback TCP it buys nothing here.
    c.insert_json5("transport/shared_memory/enabled", "false")
    c.insert_json5("listen/endpoints", endpoint if role == "listen" else "[]")
    c.insert_json5("connect/endpoints", endpoint if role == "connect" else "[]")
    return c


# Sessions opened by ``open_session`` and not yet closed, by id: what the tests' leak check
# (tests/leaks.py) reads, so that a test leaving a session open fails naming it.
_open: dict[int, object] = {}


def open_session(port: int, role: str = "listen"):
    """A zenoh session on ``loopback_config(port, role)``, registered until ``close_session``."""
    import zenoh
    session = zenoh.open(loopback_config(port, role))
    _open[id(session)] = session
    return session


def close_session(session) -> None:
    _open.pop(id(session), None)
    session.close()


def open_sessions() -> dict[int, object]:
    """The project's zenoh sessions open now, by id."""
    return dict(_open)


class Publisher:
    """The PC's zenoh face: ``telemetry(payload)``, ``status(payload)``; ``close()``."""

    def __init__(self, instance: str, port: int, role: str = "listen"):
        k = keys(instance)
        self.session = open_session(port, role)
        try:
            self._telemetry = self.session.declare_publisher(k["telemetry"])
            self._status = self.session.declare_publisher(k["status"])
            self._token = self.session.liveliness().declare_token(k["alive"])
        except BaseException:
            close_session(self.session)
            raise

    def telemetry(self, payload: bytes) -> None:
        self._telemetry.put(payload)

    def status(self, payload: bytes) -> None:
        self._status.put(payload)

    def close(self) -> None:
        for thing in (self._token, self._telemetry, self._status):
            try:
                thing.undeclare()
            except Exception:   # noqa: BLE001 - already gone with a broken session
                pass
        close_session(self.session)
