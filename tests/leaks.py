"""What a test may not leave behind: child processes, the project's shared-memory segments,
zenoh sessions. ``tests/conftest.py`` runs ``no_leaks`` around every test.

A snapshot before the test and one after tell what the test started; only that is cleaned
up (processes terminated, then killed; segments unlinked), and the test fails naming it.
Processes: the descendants of this process, at any depth. Segments: /dev/shm is shared with
every other process on the machine (other test runs too), so a new ``spm*`` segment counts
only if this process created it (``shm_open`` with O_CREAT, recorded below) or one of its
descendants holds it open or mapped; one that a child created and left when it exited is
not seen (the child itself is, while it lives).

Zenoh sessions: the project opens them through ``pc_host.host._zenoh.open_session``, which
keeps a registry of the open ones; a session a test opened and left open is closed and named.
(Read only if that module is loaded: the check imports no zenoh of its own.)
"""

from __future__ import annotations

import _posixshmem
import multiprocessing
import os
import signal
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import pytest

SHM_DIR = Path("/dev/shm")
SHM_PREFIX = "spm"          # every segment the project creates is named spm...
_TERM_WAIT_S = 2.0          # grace after SIGTERM before SIGKILL
_POLL_S = 0.01


@dataclass(frozen=True)
class Process:
    pid: int
    start_ticks: int        # /proc stat field 22: tells a reused pid from the original
    command: str

    def describe(self) -> str:
        return f"process {self.pid} ({self.command})"


def _stat(pid: int) -> tuple[str, int, int] | None:
    """(state, ppid, start ticks) of a live process, None if gone."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    fields = text.rpartition(")")[2].split()     # the command name may hold spaces and ")"
    return fields[0], int(fields[1]), int(fields[19])


def _command(pid: int) -> str:
    try:
        raw = Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return "?"
    return raw.replace(b"\0", b" ").decode(errors="replace").strip()[:120] or "?"


def descendants(root: int | None = None) -> set[Process]:
    """The live (not zombie) processes below ``root`` (default: this one), at any depth."""
    root = os.getpid() if root is None else root
    children: dict[int, list[tuple[int, int]]] = {}
    for entry in os.scandir("/proc"):
        if entry.name.isdigit():
            stat = _stat(int(entry.name))
            if stat is not None and stat[0] != "Z":
                children.setdefault(stat[1], []).append((int(entry.name), stat[2]))
    found, todo = set(), [root]
    while todo:
        for pid, ticks in children.get(todo.pop(), ()):
            found.add(Process(pid, ticks, _command(pid)))
            todo.append(pid)
    return found


def _helpers() -> set[int]:
    """multiprocessing's own long-lived helpers (resource tracker, fork server): started by
    the first use in a session and meant to outlive the test that happened to start them."""
    pids = set()
    from multiprocessing import forkserver, resource_tracker
    for helper in (resource_tracker._resource_tracker, forkserver._forkserver):
        pid = getattr(helper, "_pid", None) or getattr(helper, "_forkserver_pid", None)
        if pid:
            pids.add(pid)
    return pids


def segments() -> set[str]:
    """Names of the shared-memory segments in /dev/shm that the project would create."""
    try:
        return {e.name for e in os.scandir(SHM_DIR) if e.name.startswith(SHM_PREFIX)}
    except OSError:
        return set()


# Every segment this process creates, in order (names without the leading "/"): the
# wrapper sits under multiprocessing.shared_memory and anything else that calls shm_open.
_created: list[str] = []
_shm_open = _posixshmem.shm_open


def _recording_shm_open(path, flags, mode=0o777):
    fd = _shm_open(path, flags, mode=mode)
    if flags & os.O_CREAT:
        _created.append(str(path).lstrip("/"))
    return fd


if _posixshmem.shm_open is not _recording_shm_open:
    _posixshmem.shm_open = _recording_shm_open


def held_segments(pids) -> set[str]:
    """spm* segments that the processes ``pids`` have open or mapped."""
    prefix = f"{SHM_DIR}/{SHM_PREFIX}"
    held = set()
    for pid in pids:
        try:
            with open(f"/proc/{pid}/maps") as maps:
                held |= {line.split(None, 5)[5].strip()[len(str(SHM_DIR)) + 1:]
                         for line in maps if prefix in line}
            for fd in os.scandir(f"/proc/{pid}/fd"):
                target = os.readlink(fd.path)
                if target.startswith(prefix):
                    held.add(target[len(str(SHM_DIR)) + 1:])
        except OSError:           # gone meanwhile, or not ours to read
            continue
    return {name.removesuffix(" (deleted)") for name in held}


@dataclass(frozen=True)
class Snapshot:
    processes: frozenset[Process]
    segments: frozenset[str]
    created: int = 0              # len(_created) when taken


def snapshot() -> Snapshot:
    return Snapshot(frozenset(descendants()), frozenset(segments()), len(_created))


def leaks(before: Snapshot, after: Snapshot) -> tuple[list[Process], list[str]]:
    """What is in ``after`` and not in ``before`` and is this test's: (processes, segment
    names). A new segment is the test's if this process created it since ``before`` or a
    process the test started holds it."""
    helpers = _helpers()
    procs = sorted((p for p in after.processes - before.processes if p.pid not in helpers),
                   key=lambda p: p.pid)
    ours = set(_created[before.created:after.created]) | held_segments(p.pid for p in procs)
    return procs, sorted((after.segments - before.segments) & ours)


def _gone(p: Process) -> bool:
    stat = _stat(p.pid)
    return stat is None or stat[0] == "Z" or stat[2] != p.start_ticks


def _reap(pid: int) -> None:
    try:
        os.waitpid(pid, os.WNOHANG)
    except ChildProcessError:      # not our child (a grandchild), or reaped already
        pass


def stop(p: Process) -> None:
    """SIGTERM, up to 2 s grace, then SIGKILL; reaped if it is our child. Bounded."""
    for sig, wait_s in ((signal.SIGTERM, _TERM_WAIT_S), (signal.SIGKILL, _TERM_WAIT_S)):
        if _gone(p):
            break
        try:
            os.kill(p.pid, sig)
        except ProcessLookupError:
            break
        deadline = time.monotonic() + wait_s
        while not _gone(p) and time.monotonic() < deadline:
            time.sleep(_POLL_S)
    _reap(p.pid)


def unlink_segment(name: str) -> None:
    """Remove /dev/shm/``name`` through multiprocessing, so that the resource tracker's
    books stay balanced (on 3.11 attaching registers it; unlink() unregisters)."""
    from multiprocessing import shared_memory
    try:
        segment = shared_memory.SharedMemory(name=name)
    except FileNotFoundError:
        return
    segment.close()
    segment.unlink()


def clean_up(before: Snapshot) -> list[str]:
    """Stop and remove what appeared since ``before``; their descriptions (empty: clean)."""
    multiprocessing.active_children()          # joins finished multiprocessing children
    procs, names = leaks(before, snapshot())
    for p in procs:
        stop(p)
    for name in names:
        unlink_segment(name)
    return ([p.describe() for p in procs]
            + [f"shared-memory segment {SHM_DIR / name}" for name in names])


def zenoh_sessions() -> dict[int, object]:
    """The project's open zenoh sessions by id (none if its zenoh module is not loaded)."""
    module = sys.modules.get("pc_host.host._zenoh")
    return module.open_sessions() if module is not None else {}


def close_new_sessions(before: dict[int, object]) -> list[str]:
    """Close the sessions opened since ``before``; their descriptions."""
    module = sys.modules.get("pc_host.host._zenoh")
    found = []
    for key, session in zenoh_sessions().items():
        if key not in before:
            module.close_session(session)
            found.append(f"zenoh session {session!r}")
    return found


@pytest.fixture(autouse=True)
def no_leaks():
    """Fail a test that leaves a child process or an spm* shared-memory segment behind
    (after removing them). Torn down after the test's own fixtures, which may clean up."""
    before, sessions = snapshot(), zenoh_sessions()
    yield
    found = clean_up(before) + close_new_sessions(sessions)
    if found:
        pytest.fail("the test left behind (now removed): " + "; ".join(found), pytrace=False)
