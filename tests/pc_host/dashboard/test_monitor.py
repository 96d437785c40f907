"""``spm monitor`` over loopback: a Publisher appears, publishes, vanishes; the monitor sees it."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time

import numpy as np
import pytest
import zenoh

from pc_host.dashboard import DashboardState
from pc_host.dashboard._monitor import Monitor
from pc_host.host import Publisher
from pc_host.host._zenoh import loopback_config, router_config
from shared.errors import StartupError
from shared.records import LAYOUT_VERSION
from shared.servo_states import Fault, ServoState
from shared.telemetry_codec import encode_batch, encode_status
from tests.pc_host.dashboard.telemetry_rows import rows
from tests.processes import finished, free_port, spawn_cli, wait_for_line

_WAIT_S = 30.0              # bound on any wait for the child (a loaded 2-core machine)


def _status(tick: int) -> bytes:
    return encode_status({"state": "running", "dsp_tick": tick, "pushed": tick,
                          "last_tick": 2000, "phases": {"approach": [0, 99], "track": [100, 2000]},
                          "models": tick, "cycle_ns": {"count": 1, "p50": 16_000,
                                                       "p99": 47_000, "max": 60_000}})


def _start(port: int, instance: str, *extra: str) -> subprocess.Popen:
    return spawn_cli("monitor", "--log-s", "0.25", "--set", f"telemetry.port={port}",
                     "--set", f"dpram.instance='{instance}'", *extra)


def _read_until(proc: subprocess.Popen, text: str, lines: list[str]) -> None:
    """Read the child's stdout lines into ``lines`` until one holds ``text`` (bounded)."""
    wait_for_line(proc.stdout, text, _WAIT_S, lines)


def _finish(proc: subprocess.Popen, lines: list[str]) -> tuple[int, str]:
    code, out, err = finished(proc, _WAIT_S)
    lines.extend(out.splitlines())
    return code, err


def test_the_monitor_reports_the_appearance_the_data_and_the_disappearance():
    port, instance = free_port(), f"mon-{os.getpid()}"
    # 10 s from the monitor's connection: its retry (at most 1 s), the batches one by one
    # and the disappearance fit on a loaded machine; the monitor ends by --duration.
    proc, lines = _start(port, instance, "--duration", "10"), []
    try:
        _read_until(proc, "no emulator yet", lines)
        pub = Publisher(instance, port, "listen")
        try:
            _read_until(proc, "emulator appeared", lines)
            for k in range(5):
                state = ServoState.RUNNING if k < 4 else ServoState.HOLD
                faults = 0 if k < 4 else int(Fault.FIFO_UNDERFLOW)
                pub.status(_status(100 * k + 99))
                pub.telemetry(encode_batch(rows(np.arange(100 * k, 100 * k + 100), state=state,
                                                faults=faults, u_n=700.0), lost=3))
                # Each batch once the monitor has drawn the one before: zenoh drops what a
                # burst finds the transport busy with (load 4: batches 2-4 never arrived).
                # The status goes first on the one link: in by the time its batch is drawn
                # (after it, the last one was still on its way at the close: 4 statuses).
                _read_until(proc, "HOLD tick 499 faults FIFO_UNDERFLOW" if k == 4 else
                            f"RUNNING tick {100 * k + 99} ", lines)
        finally:
            pub.close()
        _read_until(proc, "emulator vanished", lines)
    finally:
        code, err = _finish(proc, lines)
    assert code == 0, err
    data = next(line for line in lines if "HOLD tick 499" in line)
    assert "present HOLD tick 499 faults FIFO_UNDERFLOW phase track" in data
    assert "1:near limit" in data and "missing 0 lost 3" in data
    assert lines[-1] == ("spm monitor: 500 telemetry rows in 5 batches, 5 statuses; emulator "
                         "appeared 1, vanished 1 times; 0 ticks missing")
    assert lines[-2].startswith("absent HOLD tick 499")       # the final draw


def test_an_emulator_already_there_is_present_and_ctrl_c_exits_130():
    port, instance = free_port(), f"mon-int-{os.getpid()}"
    pub = Publisher(instance, port, "listen")
    try:
        proc, lines = _start(port, instance), []
        try:
            _read_until(proc, "emulator present", lines)
            proc.send_signal(signal.SIGINT)
        finally:
            code, err = _finish(proc, lines)
    finally:
        pub.close()
    assert code == 130, err                   # interrupted (pc_host.cli._signals)
    assert lines[-1].startswith("spm monitor: 0 telemetry rows in 0 batches")


def test_a_batch_of_another_layout_is_refused_and_counted_not_fatal(config):
    port, instance = free_port(), f"mon-bad-{os.getpid()}"
    state = DashboardState(config)
    with Monitor(instance, port) as mon:
        pub = Publisher(instance, port, "listen")
        try:
            deadline = time.monotonic() + _WAIT_S
            while not mon.alive and time.monotonic() < deadline:
                mon.poll(state)
                time.sleep(0.02)
            assert mon.alive, "the Publisher's token never arrived"
            good = encode_batch(rows(np.arange(3)))
            version = b"\xa1v" + bytes([LAYOUT_VERSION])         # msgpack "v": the version
            assert good.count(version) == 1 and LAYOUT_VERSION < 99
            pub.telemetry(good.replace(version, b"\xa1v\x63"))       # version 99
            pub.telemetry(encode_batch(rows(np.arange(3, 6))))
            while mon.counts.batches < 1 and time.monotonic() < deadline:
                mon.poll(state)
                time.sleep(0.02)
        finally:
            pub.close()
    assert (mon.counts.refused, mon.counts.batches, state.rows) == (1, 1, 3)
    assert "layout version 99" in mon.counts.refused_why


@pytest.mark.parametrize("endpoint", ["tcp/192.168.1.20:7447", "tls/router.lab:7447",
                                      "tcp/[::1]:7447"])
def test_a_router_to_connect_to_is_the_only_endpoint(endpoint):
    c = router_config(endpoint)
    assert json.loads(c.get_json("mode")) == "client"
    assert json.loads(c.get_json("connect/endpoints")) == [endpoint]
    assert json.loads(c.get_json("listen/endpoints")) == []
    assert json.loads(c.get_json("scouting/multicast/enabled")) is False


@pytest.mark.parametrize("endpoint", ["192.168.1.20:7447", "tcp/host", "tcp/host:0",
                                      "udp/host:7447", "tcp/host:7447 x"])
def test_a_malformed_endpoint_is_refused_naming_it(endpoint):
    with pytest.raises(ValueError, match="expected PROTOCOL/HOST:PORT"):
        router_config(endpoint)


def _router(port: int):
    """A zenoh router on loopback, standing in for zenohd (not installed here)."""
    c = loopback_config(port, "listen")
    c.insert_json5("mode", '"router"')
    return zenoh.open(c)


def _poll_until(mon, state, done) -> None:
    deadline = time.monotonic() + _WAIT_S
    while not done() and time.monotonic() < deadline:
        mon.poll(state)
        time.sleep(0.02)


def test_through_a_router_the_monitor_is_a_client_and_sees_a_pc_that_connects_to_it(config):
    port, instance = free_port(), f"mon-rt-{os.getpid()}"
    router = _router(port)
    try:
        state = DashboardState(config)
        with Monitor(instance, 1, router=f"tcp/127.0.0.1:{port}") as mon:
            pub = Publisher(instance, port, "connect")      # telemetry.role = "connect"
            try:
                _poll_until(mon, state, lambda: mon.alive)
                pub.telemetry(encode_batch(rows(np.arange(7))))
                _poll_until(mon, state, lambda: mon.counts.batches)
            finally:
                pub.close()
            _poll_until(mon, state, lambda: not mon.alive)
    finally:
        router.close()
    assert (mon.counts.appeared, mon.counts.vanished, state.rows) == (1, 1, 7)


def test_no_router_there_is_a_startup_error_naming_it():
    where = f"tcp/127.0.0.1:{free_port()}"
    with pytest.raises(StartupError, match=f"no zenoh router at {where}"):
        Monitor("nobody", 1, router=where)
