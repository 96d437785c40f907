"""Helpers for tests that start the CLI as processes: spawn, wait for a line, kill, a port."""

from __future__ import annotations

import os
import select
import socket
import subprocess
import sys
import time

from shared.dpram import reap
from shared.instance_lock import reap_lock
from tests.conftest import REPO


def spawn_cli(*args: str, cwd=REPO) -> subprocess.Popen:
    """``spm ARGS`` as a child (this checkout first on its path), text pipes, unbuffered."""
    env = {**os.environ, "PYTHONPATH": str(REPO), "PYTHONUNBUFFERED": "1"}
    return subprocess.Popen([sys.executable, "-m", "pc_host.cli", *args], cwd=cwd, env=env,
                            text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def wait_for_line(stream, word: str, timeout_s: float, seen: list[str] | None = None) -> str:
    """The first line of ``stream`` holding ``word``; AssertionError with what came instead.
    ``seen``: a list that every line read is appended to (without its newline)."""
    end = time.monotonic() + timeout_s
    seen = [] if seen is None else seen
    start = len(seen)
    while time.monotonic() < end:
        ready, _, _ = select.select([stream], [], [], max(0.0, end - time.monotonic()))
        if not ready:
            break
        line = stream.readline()
        if not line:
            break
        seen.append(line.rstrip("\n"))
        if word in line:
            return line
    raise AssertionError(f"no {word!r} within {timeout_s} s; got: {seen[start:]!r}")


def finished(p: subprocess.Popen, timeout_s: float) -> tuple[int, str, str]:
    """(exit code, stdout, stderr) of ``p`` once it ends within ``timeout_s``; killed if not
    (or if the wait is interrupted), the error raised again."""
    try:
        out, err = p.communicate(timeout=timeout_s)
    except BaseException:
        kill(p)
        raise
    return p.returncode, out, err


def kill(p: subprocess.Popen | None) -> tuple[str, str]:
    """Kill ``p`` if it still runs (a test's own child, by its handle); its remaining output."""
    if p is None:
        return "", ""
    if p.poll() is None:
        p.kill()
    return p.communicate(timeout=10)


def kill_dsp(p: subprocess.Popen | None, instance: str) -> None:
    """``kill`` for a test's own DSP of ``instance``: if it had to be killed (the test failed
    midway), also remove the segment it could not (never a live one: ``reap``). A DSP that
    ended by itself is left to the test's own check that it removed its segment."""
    if p is None:
        return
    running = p.poll() is None
    kill(p)
    if running:
        reap(instance, 0)
        reap_lock(instance)         # its instance lock's file (never a held one)


def free_port() -> int:
    """A TCP port free on 127.0.0.1 now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]
