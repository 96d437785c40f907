"""The PC publishes the drained telemetry and its status on zenoh, loopback only."""

from __future__ import annotations

import json
import os

import zenoh

from pc_host.host import PcHost, Publisher, keys, loopback_config
from pc_host.trajectory import load_trajectory
from shared.config import load_config
from shared.servo_states import ServoState
from shared.telemetry_codec import decode_batch, decode_status
from tests.pc_host.host.fake_dsp import FakeDsp
from tests.processes import free_port


def _drain(sub) -> list[bytes]:
    got = []
    for _ in range(100_000):            # bounded: the queue holds what arrived
        sample = sub.try_recv()
        if sample is None:
            break
        got.append(bytes(sample.payload.to_bytes()))
    return got


def test_loopback_config_names_only_the_loopback_endpoint():
    text = str(loopback_config(7447, "listen"))
    plain = json.loads(loopback_config(7447, "connect").get_json("connect/endpoints"))
    assert plain == ["tcp/127.0.0.1:7447"]
    assert json.loads(loopback_config(7447, "listen").get_json("listen/endpoints")) == \
        ["tcp/127.0.0.1:7447"]
    assert json.loads(loopback_config(7447, "listen").get_json("scouting/multicast/enabled")) \
        is False
    assert "0.0.0.0" not in text and "[::]" not in text


def test_telemetry_published_on_zenoh_reaches_a_subscriber():
    port = free_port()
    config = load_config(None, [f"dpram.instance='pct-zenoh-{os.getpid()}'",
                                "host.settle_s=0.05", "telemetry.batch_s=0.02"])
    k = keys(config.dpram.instance)
    session = zenoh.open(loopback_config(port, "listen"))   # the test listens, the PC connects
    try:
        telemetry = session.declare_subscriber(k["telemetry"])
        status = session.declare_subscriber(k["status"])
        with FakeDsp(config) as dsp:
            host = PcHost(config, load_trajectory("ptp:x=5mm,T=0.5"),
                          open_publisher=lambda: Publisher(config.dpram.instance, port,
                                                           "connect"))
            report = host.run()
        assert dsp.error is None and report.exit_code == 0
        batches = [decode_batch(p) for p in _drain(telemetry)]
        statuses = [decode_status(p) for p in _drain(status)]
        telemetry.undeclare()
        status.undeclare()
    finally:
        session.close()
    assert batches, "no telemetry batch arrived"
    rows = [r for r, _ in batches]
    ticks = [int(t) for r in rows for t in r["feedback"]["tick"]]
    assert ticks == sorted(ticks) and len(set(ticks)) == len(ticks)
    assert len(ticks) > 0.5 * report.telemetry_read
    assert any(int(s) == ServoState.RUNNING for r in rows for s in r["feedback"]["state"])
    assert statuses and statuses[-1]["state"] == "done"
    assert statuses[-1]["phases"] == report.phases


def test_a_session_leaves_nothing_in_dev_shm():
    # Zenoh's shared-memory transport would leave /dev/shm/<n>.zenoh behind every process.
    assert json.loads(loopback_config(7447).get_json("transport/shared_memory/enabled")) is False
    before = set(os.listdir("/dev/shm"))
    session = zenoh.open(loopback_config(free_port()))
    try:
        session.put("spm/test/shm", b"x")
    finally:
        session.close()
    assert {n for n in set(os.listdir("/dev/shm")) - before if n.endswith(".zenoh")} == set()


def test_the_publisher_opener_is_none_when_telemetry_is_off_or_not_wanted():
    on, off = load_config(), load_config(None, ["telemetry.enabled=false"])
    assert Publisher.opener(off) is None
    assert Publisher.opener(on, wanted=False) is None
    assert callable(Publisher.opener(on))          # opens nothing until called
