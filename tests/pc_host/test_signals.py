"""SIGINT, SIGTERM and SIGHUP to every ``spm`` command, at a few moments: one controlled stop,
acknowledged on stderr ("stopping: ..."), no traceback, exit 130 (``spm dsp`` once serving:
0, its documented code for a requested stop), and nothing left of it: no process of its
tree, no /dev/shm entry of its instance or of its lock-step harness, no run folder for a
run that never moved (pc_host.cli._signals, dsp_node._process).

"start-up" is the moment the command's handlers are in place (read from /proc: the mask of
caught signals) while its modules load, kernels and all; "mid-run" is once it serves or
moves (a line it prints then)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time

import pytest

from shared.dpram import SHM_DIR
from tests.conftest import REPO
from tests.processes import free_port

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
START_S = 120.0      # imports (and a compile on a new checkout) on a loaded 2-core machine
RUN_S = 150.0        # a DSP's start-up and a run's first motion, loaded machine (the
                     # mid-run tests carry their own timeout: these two and the stop)
ACK_S = 5.0          # the acknowledgement is immediate; this is the loaded machine's margin
END_S = 150.0        # the controlled stop, the report (figures), the DSP's own stop


class Cli:
    """``spm ARGS`` as a child, its output lines read by threads (with arrival times) and
    every process of its tree recorded while it runs."""

    def __init__(self, *args: str, instance: str = ""):
        self.instance = instance
        env = {**os.environ, "PYTHONPATH": str(REPO), "PYTHONUNBUFFERED": "1"}
        self.p = subprocess.Popen([sys.executable, "-m", "pc_host.cli", *args], cwd=REPO,
                                  env=env, text=True, stdout=subprocess.PIPE,
                                  stderr=subprocess.PIPE)
        self.lines: list[tuple[float, str, str]] = []      # (monotonic, stream, line)
        self.tree: set[int] = set()
        self._threads = [threading.Thread(target=self._read, args=(s, n), daemon=True)
                         for s, n in ((self.p.stdout, "out"), (self.p.stderr, "err"))]
        self._threads.append(threading.Thread(target=self._watch, daemon=True))
        for t in self._threads:
            t.start()

    def _read(self, stream, name: str) -> None:
        for line in stream:
            self.lines.append((time.monotonic(), name, line.rstrip("\n")))

    def _watch(self) -> None:
        import psutil

        while self.p.poll() is None:
            try:
                self.tree.update(c.pid for c in psutil.Process(self.p.pid).children(True))
            except psutil.Error:
                pass
            time.sleep(0.05)

    def text(self, name: str) -> str:
        return "\n".join(line for _, n, line in self.lines if n == name)

    def wait_caught(self, timeout_s: float) -> None:
        """Until the child catches all three stop signals (its entry installed them)."""
        want = sum(1 << (s - 1) for s in STOP_SIGNALS)
        end = time.monotonic() + timeout_s
        while time.monotonic() < end and self.p.poll() is None:
            try:
                status = open(f"/proc/{self.p.pid}/status").read()
            except OSError:
                break
            caught = int(status.split("SigCgt:")[1].split()[0], 16)
            if caught & want == want:
                return
            time.sleep(0.005)
        raise AssertionError(f"the stop signals not caught within {timeout_s} s")

    def wait_line(self, word: str, timeout_s: float) -> None:
        """Until a line holds ``word``; ``shm:NAME`` instead: until /dev/shm/NAME exists
        (``{pid}`` in it: the child's PID; spm sim prints nothing while it runs)."""
        end = time.monotonic() + timeout_s
        while time.monotonic() < end and self.p.poll() is None:
            if word.startswith("shm:"):
                if os.path.exists(os.path.join(SHM_DIR, word[4:].format(pid=self.p.pid))):
                    return
            elif any(word in line for _, _, line in self.lines):
                return
            time.sleep(0.02)
        raise AssertionError(f"no {word!r} within {timeout_s} s: {self.lines[-20:]!r}")

    def end(self, timeout_s: float) -> int:
        try:
            code = self.p.wait(timeout_s)
        finally:
            self._kill_tree()
        for t in self._threads:
            t.join(5)
        return code

    def kill(self) -> None:
        """A test's last act: kill what is left of the tree (a failed test's), then remove
        what a killed DSP of the test's instance left (after the checks: they must see it)."""
        self._kill_tree()
        if self.instance:
            from shared.dpram import reap
            from shared.instance_lock import reap_lock

            reap(self.instance, 0)
            reap_lock(self.instance)

    def _kill_tree(self) -> None:
        """The child, then its recorded descendants (this test's own, by PID)."""
        if self.p.poll() is None:
            self.p.kill()
            self.p.wait(10)
        for pid in self.tree:
            if _alive(pid):
                os.kill(pid, signal.SIGKILL)


def _alive(pid: int) -> bool:
    import psutil

    try:
        return psutil.Process(pid).status() != psutil.STATUS_ZOMBIE
    except psutil.Error:
        return False


def _stop_and_check(cli: Cli, sig: int, instance: str, code: int, tmp_path) -> str:
    """Send ``sig``, then check the outcome every command owes; its stderr."""
    sent = time.monotonic()
    cli.p.send_signal(sig)
    got = cli.end(END_S)
    err = cli.text("err")
    name = signal.Signals(sig).name
    acks = [t for t, n, line in cli.lines if n == "err" and f"stopping: {name}" in line]
    assert got == code, f"exit {got}, expected {code}:\n{err}"
    assert acks, f"no 'stopping: {name}' on stderr:\n{err}"
    assert acks[0] - sent < ACK_S, f"acknowledged {acks[0] - sent:.1f} s after the signal"
    assert "Traceback" not in err and "Traceback" not in cli.text("out"), err
    deadline = time.monotonic() + END_S            # the DSP's own controlled stop
    while any(_alive(pid) for pid in cli.tree) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not [pid for pid in cli.tree if _alive(pid)], "a process of the command is left"
    left = [n for n in os.listdir(SHM_DIR)
            if instance in n or n.startswith(f"spm-lockstep-{cli.p.pid}-")]
    assert not left, f"left in {SHM_DIR}: {left}"
    return err


def _command(name: str, tmp_path, instance: str) -> list[str]:
    sets = ["--set", f"dpram.instance='{instance}'", "--set", f"telemetry.port={free_port()}"]
    out = str(tmp_path / "out")
    return {
        "run": ["run", "--trajectory", "ptp:z=5mm,T=20", "--out", out, "--no-telemetry",
                *sets],
        "sim": ["sim", "--trajectory", "ptp:z=5mm,T=60", "--out", out, *sets],
        "dsp": ["dsp", *sets],
        "pc": ["pc", "--trajectory", "ptp:z=5mm,T=2", *sets],
        "monitor": ["monitor", *sets],
        "check": ["check", "paper"],
        "ik": ["ik", "paper-smooth", "-o", out],
        "dynamics": ["dynamics", "paper-smooth", "-o", out],
        "warm-up": ["warm-up"],
    }[name]


# Each command once at its start-up, the three signals in turn (the mechanism is one: the
# CLI's entry), so the table stays short.
START_CASES = [(c, STOP_SIGNALS[i % 3]) for i, c in enumerate(
    ("run", "sim", "dsp", "pc", "monitor", "check", "ik", "dynamics", "warm-up"))]


@pytest.mark.parametrize("command,sig", START_CASES,
                         ids=[f"{c}-{s.name}" for c, s in START_CASES])
def test_a_stop_signal_during_the_start_up_exits_130_leaving_nothing(tmp_path, command, sig):
    instance = f"t-sig-{os.getpid()}-{command}"
    cli = Cli(*_command(command, tmp_path, instance), instance=instance)
    try:
        cli.wait_caught(START_S)
        _stop_and_check(cli, sig, instance, 130, tmp_path)
        assert not (tmp_path / "out").exists()      # nothing moved: no run folder, no file
    finally:
        cli.kill()


# (command, what says it serves or moves, exit code after a stop signal)
MID_CASES = [("run", signal.SIGHUP, "running ptp", 130),
             ("sim", signal.SIGTERM, "shm:spm-lockstep-{pid}-1", 130),   # its segment in use
             ("dsp", signal.SIGHUP, "ready", 0)]


@pytest.mark.slow
@pytest.mark.timeout(RUN_S + 2 * END_S)   # start-up, stop and report on a loaded machine
@pytest.mark.parametrize("command,sig,line,code", MID_CASES,
                         ids=[f"{c}-{s.name}-{w}" for c, s, w, _ in MID_CASES])
def test_a_stop_signal_mid_run_is_one_controlled_stop_leaving_nothing(tmp_path, command, sig,
                                                                      line, code):
    instance = f"t-sig-{os.getpid()}-{command}"
    cli = Cli(*_command(command, tmp_path, instance), instance=instance)
    try:
        cli.wait_line(line, RUN_S)
        _stop_and_check(cli, sig, instance, code, tmp_path)
    finally:
        cli.kill()
    if command == "run" and line == "running ptp":      # it moved: the stop is on record
        import json

        meta = json.loads((tmp_path / "out" / "run.json").read_text())
        assert meta["outcome"].startswith("stopped on request") and meta["state"] == "IDLE"
        assert meta["log"]["complete"] is True


_NATIVE = """
import hashlib, sys, threading, time
from pc_host.cli import _signals
_signals.install("spm test")
_signals._state.compiling = int(sys.argv[1])      # as inside a numba compile, or not
# "ready" from another thread once the main one is inside the native call (it releases the
# GIL): printed before the call, a signal could land first, between two bytecodes, and the
# Python handler ran instead (an uncaught KeyboardInterrupt here: -2, not the thread's 130)
threading.Thread(target=lambda: (time.sleep(0.3), print("ready", flush=True)),
                 daemon=True).start()
hashlib.pbkdf2_hmac("sha256", b"x", b"y", int(sys.argv[2]))   # native: no bytecode for long
print("the native call returned", flush=True)
"""


@pytest.mark.parametrize("compiling", [1, 0])
def test_a_signal_inside_a_long_native_compile_ends_the_process_only_while_compiling(compiling):
    """The main thread in native code (an LLVM pass) runs no Python handler: while a kernel
    compiles, the wake-up thread ends the process after GRACE_S, exit 130; outside a
    compile it leaves the signal to the handler (which runs when the call returns)."""
    from pc_host.cli._signals import GRACE_S

    env = {**os.environ, "PYTHONPATH": str(REPO)}
    # the other one lasts seconds: past the 0.3 s before "ready" on a fast machine
    rounds = 3_000_000 if compiling == 0 else 300_000_000     # the compiling one never ends
    p = subprocess.Popen([sys.executable, "-c", _NATIVE, str(compiling), str(rounds)],
                         cwd=REPO, env=env, text=True, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE)
    try:
        assert p.stdout.readline().strip() == "ready"
        sent = time.monotonic()
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=START_S)
        took = time.monotonic() - sent
    finally:
        if p.poll() is None:
            p.kill()
            p.wait(10)
    if compiling:
        assert p.returncode == 130 and "ending the kernel compile" in err, err
        assert "the native call returned" not in out
        assert took < GRACE_S + ACK_S
    else:
        assert "ending the kernel compile" not in err
        assert "KeyboardInterrupt" in err        # the handler's, once the call returned


def test_a_stop_signal_after_the_command_returned_is_not_a_death_by_sigint(tmp_path):
    """The console script's process: a signal during the interpreter's shutdown (after main
    returned; seconds of garbage collection after numba's compiles on a loaded machine) was
    a KeyboardInterrupt there, or a death by SIGINT (-2) instead of the command's exit code."""
    script = ("import os, signal, sys, time\n"
              "from pc_host.cli import main\n"
              "sys.argv = ['spm', 'config', 'describe', 'dsp']\n"
              "code = main()\n"
              "os.kill(os.getpid(), signal.SIGINT)\n"
              "time.sleep(0.3)\n"
              "sys.exit(code)\n")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=120, cwd=REPO, env={**os.environ, "PYTHONPATH": str(REPO)})
    assert done.returncode == 0, done.stderr
    assert "Traceback" not in done.stderr and "KeyboardInterrupt" not in done.stderr
    assert "SIGINT received: the command has ended, exiting" in done.stderr
