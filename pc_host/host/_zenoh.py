"""Zenoh sessions of the PC and the monitor: telemetry batches, the PC's status, a liveliness
token.

Every session is loopback only by default: multicast and gossip scouting off, one endpoint
``tcp/127.0.0.1:<port>`` to listen on (or connect to), never another address. The one
exception is asked for by name: ``spm monitor --connect tcp/HOST:PORT`` is a client of the
zenohd router there (on another machine, docs/monitor.md) and listens nowhere. Open a
session only after any fork (a session does not survive ``fork``), and never call zenoh from
inside one of its callbacks.
"""

from __future__ import annotations

import json
import re

from shared.config._host import LOOPBACK

# An endpoint the monitor may connect to: protocol/host:port, the host a name, an IPv4
# address or a bracketed IPv6 address.
_ENDPOINT = re.compile(r"(tcp|tls|quic)/(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9][A-Za-z0-9.-]*):(\d{1,5})")
# A connecting session retries every 0.2 s at first, then at most every 1 s (zenoh's own
# default is 1 s up to 4 s): a monitor started before the emulator sees it within a second.
_RETRY = '{"period_init_ms": 200, "period_max_ms": 1000, "period_increase_factor": 2}'


def keys(instance: str) -> dict[str, str]:
    """The key expressions of an instance."""
    root = f"spm/{instance}"
    return {"telemetry": f"{root}/dsp/telemetry", "status": f"{root}/pc/status",
            "alive": f"{root}/pc/alive"}


def loopback_endpoint(port: int) -> str:
    """``tcp/127.0.0.1:<port>``: the one endpoint of a loopback session."""
    return f"tcp/{LOOPBACK}:{int(port)}"


def loopback_config(port: int, role: str = "listen"):
    """A zenoh.Config of a peer that listens on (role "listen") or connects to (role
    "connect") ``loopback_endpoint(port)`` and nothing else."""
    endpoint = loopback_endpoint(port)
    return _peer_config([endpoint] if role == "listen" else [],
                        [endpoint] if role == "connect" else [])


def router_config(endpoint: str):
    """A zenoh.Config of a client of the zenoh router (zenohd) at ``endpoint``
    (``tcp/HOST:PORT``), listening nowhere; ValueError naming what does not fit.

    A client, not a peer: zenoh 1.10's router passes a peer's data on to clients, not to
    other peers that also only connect to it (measured: a peer monitor got nothing)."""
    m = _ENDPOINT.fullmatch(endpoint)
    if m is None or not 1 <= int(m.group(3)) <= 65535:
        raise ValueError(f"zenoh endpoint: found {endpoint!r}, expected PROTOCOL/HOST:PORT "
                         "with PROTOCOL tcp, tls or quic and PORT 1..65535 (e.g. "
                         "tcp/192.168.1.20:7447)")
    return _peer_config([], [endpoint], mode="client")


def _peer_config(listen: list[str], connect: list[str], mode: str = "peer"):
    import zenoh
    c = zenoh.Config()
    c.insert_json5("mode", json.dumps(mode))
    c.insert_json5("scouting/multicast/enabled", "false")
    c.insert_json5("scouting/gossip/enabled", "false")
    # Zenoh 1.x's shared-memory transport leaves a /dev/shm/<n>.zenoh file behind every
    # process that opened a session; over loopback TCP it buys nothing here.
    c.insert_json5("transport/shared_memory/enabled", "false")
    c.insert_json5("listen/endpoints", json.dumps(listen))
    c.insert_json5("connect/endpoints", json.dumps(connect))
    if connect and mode == "peer":
        c.insert_json5("connect/retry", _RETRY)
    return c


# Sessions opened by ``open_session`` and not yet closed, by id: what the tests' leak check
# (tests/leaks.py) reads, so that a test leaving a session open fails naming it.
_open: dict[int, object] = {}


def open_session(port: int, role: str = "listen", router: str | None = None):
    """A zenoh session on ``loopback_config(port, role)`` (or, given ``router``, on
    ``router_config(router)``), registered until ``close_session``."""
    import zenoh
    config = loopback_config(port, role) if router is None else router_config(router)
    session = zenoh.open(config)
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

    @classmethod
    def opener(cls, config, wanted: bool = True):
        """PcHost's ``open_publisher`` for ``config``'s [telemetry] (a call that opens one
        after the attach), or None when it is off or not ``wanted`` (--no-telemetry)."""
        tel = config.telemetry
        if not (wanted and tel.enabled):
            return None
        return lambda: cls(config.dpram.instance, tel.port, tel.role)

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
