"""Ownership and clean-up of the segment: who removes it, stale ones, refused ones."""

from __future__ import annotations

import dataclasses
import os
import signal
import stat
import time

import numpy as np
import pytest

from shared import records
from shared.dpram import MAP_VERSION, Dpram, Side, reap, segment_path
from shared.dpram._map import HEADER, header_crc
from shared.errors import StartupError
from tests.shared.dpram.procs import CTX, child, hold, wait_beating


def exists(cfg) -> tuple[bool, bool]:
    path = segment_path(cfg.instance)
    return os.path.exists(path), os.path.exists(path + ".bell")


def kill(proc) -> None:
    os.kill(proc.pid, signal.SIGKILL)
    proc.join(30)
    assert proc.exitcode == -signal.SIGKILL


def test_segment_and_bell_are_private_and_go_with_their_creator(cfg):
    with Dpram.create(cfg) as dp:
        path = segment_path(cfg.instance)
        assert os.path.basename(path) == f"spm-{cfg.instance}"
        assert stat.S_IMODE(os.stat(path).st_mode) == 0o600
        assert stat.S_ISFIFO(os.stat(path + ".bell").st_mode)
        assert stat.S_IMODE(os.stat(path + ".bell").st_mode) == 0o600
    assert exists(cfg) == (False, False)
    dp.close()  # twice is fine


def test_an_attacher_never_removes_the_segment_even_when_its_process_exits(cfg):
    """The cpython 82300 trap: a process that only attached exits; the segment stays."""
    with Dpram.create(cfg) as dp:
        ready, release = CTX.Event(), CTX.Event()
        with child(hold, cfg, Side.DSP, False, ready, release) as proc:
            assert wait_beating(dp, ready)
            release.set()
            proc.join(30)
            assert proc.exitcode == 0
        assert exists(cfg) == (True, True)
        assert not dp.peer_alive(time.perf_counter_ns())  # it said goodbye (PID 0)


def test_close_with_a_view_still_alive_does_not_raise(cfg):
    dp = Dpram.create(cfg)
    view = np.frombuffer(dp.segment.buf, np.uint8, count=16)
    dp.close()
    assert exists(cfg) == (False, False)
    del view


def test_a_second_live_instance_is_refused_naming_the_pid(cfg):
    ready, release = CTX.Event(), CTX.Event()
    with child(hold, cfg, Side.PC, True, ready, release) as proc:
        assert ready.wait(30)
        with pytest.raises(StartupError, match=f"in use by PID {proc.pid}"):
            Dpram.create(cfg)
        release.set()
    assert exists(cfg) == (False, False)


def test_a_second_process_on_the_same_side_is_refused_naming_the_pid(cfg):
    with Dpram.create(cfg) as dp:
        ready, release = CTX.Event(), CTX.Event()
        with child(hold, cfg, Side.DSP, False, ready, release) as proc:
            assert wait_beating(dp, ready)
            assert dp.peer_alive(time.perf_counter_ns())
            with pytest.raises(StartupError, match=f"dsp side is held by PID {proc.pid}"):
                Dpram.attach(cfg, Side.DSP)
            release.set()


def test_after_sigkill_of_the_creator_its_supervisor_removes_the_segment(cfg):
    ready, release = CTX.Event(), CTX.Event()
    with child(hold, cfg, Side.PC, True, ready, release) as proc:
        assert ready.wait(30)
        pid = proc.pid
        kill(proc)
    assert exists(cfg) == (True, True)  # what a SIGKILLed creator leaves
    timeout_ns = int(cfg.heartbeat_timeout_s * 1e9)
    removed = reap(cfg.instance, timeout_ns)
    assert f"PID {pid} gone" in removed
    assert exists(cfg) == (False, False)
    assert reap(cfg.instance, timeout_ns) is None


def test_the_supervisor_leaves_a_live_segment_alone(cfg):
    with Dpram.create(cfg):
        assert reap(cfg.instance, int(1e9)) is None
        assert exists(cfg) == (True, True)


def test_after_sigkill_of_the_attacher_the_creator_sees_it_and_removes_the_segment(cfg):
    with Dpram.create(cfg) as dp:
        ready, release = CTX.Event(), CTX.Event()
        with child(hold, cfg, Side.DSP, False, ready, release) as proc:
            assert wait_beating(dp, ready)
            assert dp.peer_alive(time.perf_counter_ns())
            kill(proc)
            assert not dp.peer_alive(time.perf_counter_ns())
        # The DSP side can be taken again by a new process (here: this one).
        again = Dpram.attach(cfg, Side.DSP)
        again.close()
    assert exists(cfg) == (False, False)


def test_a_stale_segment_of_a_dead_creator_is_replaced(cfg):
    ready, release = CTX.Event(), CTX.Event()
    with child(hold, cfg, Side.PC, True, ready, release) as proc:
        assert ready.wait(30)
        pid = proc.pid
        kill(proc)
    with pytest.raises(StartupError, match=rf"stale \(pc: PID {pid} gone; dsp: none\)"):
        Dpram.attach(cfg)
    with Dpram.create(cfg) as dp:
        assert f"pc: PID {pid} gone" in dp.segment.replaced
        assert dp.segment.buf[:8] == b"SPMDPRAM"
    assert exists(cfg) == (False, False)


def test_a_segment_whose_heartbeats_died_is_replaced(cfg):
    """A live PID whose heartbeat stopped (a hung process, or the PID reused) holds nothing;
    the old creator's close then leaves the new segment alone."""
    short = dataclasses.replace(cfg, heartbeat_timeout_s=0.05)
    old = Dpram.create(short)
    try:
        with pytest.raises(StartupError, match="in use by PID"):
            Dpram.create(short)
        time.sleep(0.1)
        new = Dpram.create(short)
        try:
            assert f"pc: PID {os.getpid()} heartbeat" in new.segment.replaced
            old.close()
            assert exists(cfg) == (True, True)
        finally:
            new.close()
    finally:
        old.close()
    assert exists(cfg) == (False, False)


def test_attaching_to_no_segment_says_so(cfg):
    with pytest.raises(StartupError, match="not found"):
        Dpram.attach(cfg)


def patch_header(cfg, field: str, value, fix_crc: bool) -> None:
    """Rewrite one header field of the segment in place (as another build or a stray write
    would have), with a matching checksum or not."""
    with open(segment_path(cfg.instance), "r+b") as f:
        h = np.frombuffer(bytearray(f.read(HEADER.itemsize)), HEADER)[0]
        h[field] = value
        if fix_crc:
            h["header_crc32"] = header_crc(h.tobytes())
        f.seek(0)
        f.write(h.tobytes())


@pytest.mark.parametrize(("field", "value", "fix_crc", "message"), [
    ("magic", 0x1234, False, "not a dual-port RAM: magic 0x0000000000001234"),
    ("magic", 0, False, "not initialised"),
    ("fifo_capacity", 16, False, "header corrupted: header_crc32"),
    ("records_version", records.LAYOUT_VERSION + 1, True,
     f"another layout version: records_version {records.LAYOUT_VERSION + 1}, expected "
     f"{records.LAYOUT_VERSION}"),
    ("map_version", 99, True, f"another layout version: map_version 99, expected {MAP_VERSION}"),
    ("telemetry_bytes", records.TELEMETRY.itemsize + 8, True,
     f"another layout version: telemetry_bytes {records.TELEMETRY.itemsize + 8}, expected "
     f"{records.TELEMETRY.itemsize}"),
    ("fifo_capacity", 12, True, "header corrupted: fifo_capacity 12, expected a power of two"),
    ("fifo_capacity", 16, True, "header corrupted: segment_bytes"),
])
def test_a_bad_header_is_refused_saying_what_is_wrong(cfg, field, value, fix_crc, message):
    with Dpram.create(cfg):
        patch_header(cfg, field, value, fix_crc)
        with pytest.raises(StartupError, match=message) as info:
            Dpram.attach(cfg)
        assert "refused" in str(info.value)
        with pytest.raises(StartupError, match="not replaced"):
            Dpram.create(cfg)


def test_a_segment_too_short_for_a_header_is_refused(cfg):
    path = segment_path(cfg.instance)
    fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_RDWR, 0o600)
    os.write(fd, b"SPM")
    os.close(fd)
    with pytest.raises(StartupError, match="too short: 3 bytes"):
        Dpram.attach(cfg)


def test_a_segment_left_uninitialised_by_a_dead_creator_is_replaced_once_old(cfg):
    """A creator killed between creating the file and writing the magic leaves zeros: refused
    while it could still be being written, replaced once older than the heartbeat timeout."""
    path = segment_path(cfg.instance)
    fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_RDWR, 0o600)
    os.ftruncate(fd, 4096)
    os.close(fd)
    with pytest.raises(StartupError, match="not initialised"):
        Dpram.create(cfg)
    past = time.time() - 2 * cfg.heartbeat_timeout_s
    os.utime(path, (past, past))
    with Dpram.create(cfg) as dp:
        assert "not initialised for" in dp.segment.replaced


def test_a_segment_without_its_doorbell_is_refused_saying_so(cfg):
    with Dpram.create(cfg):
        os.unlink(segment_path(cfg.instance) + ".bell")
        with pytest.raises(StartupError, match=r"its doorbell .*\.bell: No such file"):
            Dpram.attach(cfg)
