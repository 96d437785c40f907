"""The leak fixture (tests/leaks.py): it fails a test that leaves a child process, an spm*
shared-memory segment or a zenoh session behind, names it, and removes it; a clean test passes."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from multiprocessing import shared_memory

from tests import leaks

_LEAKY = '''
import subprocess, sys
from multiprocessing import shared_memory

import pytest

from tests.leaks import no_leaks  # noqa: F401

SLEEPER = [sys.executable, "-c", "import time; time.sleep(120)"]


def test_leaks_a_process():
    proc = subprocess.Popen(SLEEPER)
    with open(r"{pidfile}", "w") as f:
        f.write(str(proc.pid))


def test_leaks_a_segment():
    shared_memory.SharedMemory(name="{name}", create=True, size=64).close()


def test_stops_its_process_and_unlinks_its_segment():
    proc = subprocess.Popen(SLEEPER)
    segment = shared_memory.SharedMemory(name="{name}_ok", create=True, size=64)
    proc.kill()
    proc.wait(timeout=10)
    segment.close()
    segment.unlink()
'''


def test_a_leaking_test_fails_naming_what_it_left_and_it_is_removed(pytester, tmp_path):
    name, pidfile = f"spm_leaktest_{os.getpid()}", tmp_path / "pid"
    pytester.makepyfile(test_leaky=_LEAKY.format(name=name, pidfile=pidfile))
    result = pytester.runpytest_inprocess("-p", "no:cacheprovider", "-q")
    result.assert_outcomes(passed=3, errors=2)
    out = result.stdout.str()
    assert "ERROR at teardown of test_leaks_a_process" in out
    pid = int(pidfile.read_text())
    assert f"the test left behind (now removed): process {pid} (" in out
    assert "time.sleep(120)" in out
    assert all(p.pid != pid for p in leaks.descendants())
    assert "ERROR at teardown of test_leaks_a_segment" in out
    assert f"the test left behind (now removed): shared-memory segment /dev/shm/{name}" in out
    assert not (leaks.SHM_DIR / name).exists()


def test_leaks_compares_snapshots_and_ignores_what_was_there_before():
    before = leaks.snapshot()
    segment = shared_memory.SharedMemory(name=f"spm_unit_{os.getpid()}", create=True, size=64)
    proc = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(120)"])
    try:
        procs, names = leaks.leaks(before, leaks.snapshot())
        assert [p.pid for p in procs] == [proc.pid] and names == [segment.name]
        assert leaks.leaks(leaks.snapshot(), leaks.snapshot()) == ([], [])
        found = leaks.clean_up(before)
        assert len(found) == 2 and str(proc.pid) in found[0] and segment.name in found[1]
        assert proc.wait(timeout=10) is not None
        assert not (leaks.SHM_DIR / segment.name).exists()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
        segment.close()


def test_grandchildren_are_found_too():
    before = leaks.snapshot()
    code = ("import subprocess, sys, time; "
            "subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(120)']); "
            "time.sleep(120)")
    # Its own process group, so that the finally below kills the grandchild too, whatever
    # the code under test does.
    proc = subprocess.Popen([sys.executable, "-c", code], start_new_session=True)
    try:
        for _ in range(500):                  # bounded: up to 5 s for the grandchild to start
            found, _ = leaks.leaks(before, leaks.snapshot())
            if len(found) == 2:
                break
            time.sleep(0.01)
        assert len(found) == 2 and found[0].pid == proc.pid
        leaks.clean_up(before)
        assert leaks.leaks(before, leaks.snapshot()) == ([], [])
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.wait(timeout=10)


def test_a_segment_someone_else_creates_meanwhile_is_left_alone():
    """/dev/shm is the machine's: another test run's segment is not this test's leak."""
    before = leaks.snapshot()
    other = leaks.SHM_DIR / f"spm_other_{os.getpid()}"
    other.write_bytes(b"\0" * 64)          # as another process's shm_open would, unseen here
    try:
        assert leaks.leaks(before, leaks.snapshot()) == ([], [])
        assert leaks.clean_up(before) == [] and other.exists()
    finally:
        other.unlink()


def test_a_segment_a_child_holds_is_found_with_the_child():
    before = leaks.snapshot()
    name = f"spm_child_{os.getpid()}"
    code = ("import sys, time; from multiprocessing import shared_memory; "
            f"s = shared_memory.SharedMemory(name={name!r}, create=True, size=64); "
            "print('ready', flush=True); time.sleep(120)")
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline() == "ready\n"
        procs, names = leaks.leaks(before, leaks.snapshot())
        # the child, and the resource tracker that its shared_memory started below it
        assert procs[0].pid == proc.pid and len(procs) <= 2 and names == [name]
        found = leaks.clean_up(before)
        assert f"shared-memory segment /dev/shm/{name}" in found
        assert not (leaks.SHM_DIR / name).exists() and proc.poll() is not None
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait(timeout=10)
        proc.stdout.close()
        leaks.unlink_segment(name)


def test_unlinking_a_segment_that_is_gone_is_a_no_op():
    name = f"spm_not_there_{os.getpid()}"
    leaks.unlink_segment(name)
    assert not (leaks.SHM_DIR / name).exists()


def test_a_zenoh_session_left_open_is_closed_and_named():
    from pc_host.host import _zenoh
    from tests.processes import free_port as _free_port

    before = leaks.zenoh_sessions()
    session = _zenoh.open_session(_free_port())
    try:
        assert id(session) in leaks.zenoh_sessions()
        found = leaks.close_new_sessions(before)
        assert len(found) == 1 and found[0].startswith("zenoh session ")
        assert leaks.zenoh_sessions() == before
        assert leaks.close_new_sessions(before) == []
    finally:
        if id(session) in _zenoh.open_sessions():
            _zenoh.close_session(session)
