"""The launcher's DSP child: ``python -m dsp_node`` started by module name, watched by PID.

The child runs in a session of its own, so that Ctrl-C at the terminal reaches the launcher
only: the launcher brings the platform to rest through the PC first and then stops the DSP
itself (SIGINT, then SIGKILL after a timeout). Its standard output and error go to a log file
in the run folder (never a pipe: a full pipe would block the 1 ms loop on a write), which the
launcher reads for the DSP's "ready" line and, at the end, for its timing summary. The
child is told the launcher's PID (``--launcher-pid``) and arms the kernel's death signal
with it from its first instructions (shared.lifeline): if the launcher dies, at any moment
of the start-up or after, the DSP stops by itself within a second or so and exits 1. A
segment and an instance lock left by a killed DSP are reaped.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path

from pc_host.run import _warm
from shared.clock import seconds_to_ns
from shared.dpram import reap
from shared.dsp_command import command
from shared.errors import StartupError
from shared.instance_lock import reap_lock
from shared.realtime import RealtimeOptions

READY = "spm dsp: ready"
_POLL_S = 0.05


class DspProcess:
    """One DSP child. ``start`` returns once it is ready (raises StartupError naming the log's
    last lines if it exits first or does not get ready in ``ready_timeout_s``); ``stop``
    ends it (idempotent); ``log_text()`` is what it printed so far."""

    def __init__(self, config_file: Path, log_file: Path, dpram, timing_file: Path | None = None,
                 realtime: RealtimeOptions | None = None):
        """``config_file``: the TOML the DSP loads (the launcher's resolved config);
        ``dpram``: that config's ``[dpram]`` section (the instance to reap after it, and the
        heartbeat timeout that tells a dead side from a live one); ``timing_file``: where the
        DSP writes its timing summary and floor as JSON when it stops (``timing()``);
        ``realtime``: its real-time settings (None: the defaults)."""
        self.config_file, self.log_file = Path(config_file), Path(log_file)
        self.timing_file = None if timing_file is None else Path(timing_file)
        self.instance = dpram.instance
        self._stale_ns = seconds_to_ns(dpram.heartbeat_timeout_s)
        self.argv = command(config_file, options=realtime, timing_json=self.timing_file,
                            launcher_pid=os.getpid())
        self.proc: subprocess.Popen | None = None
        self.returncode: int | None = None
        self.reaped: str | None = None     # what reap() removed after the child ended

    @property
    def pid(self) -> int | None:
        return None if self.proc is None else self.proc.pid

    def start(self, ready_timeout_s: float, should_stop=lambda: False) -> bool:
        """Start it and wait for its "ready"; False if ``should_stop()`` (polled) asked for
        a stop first (the caller stops it)."""
        _warm.wait()           # the DSP's kernels compiled beside the PC's: loaded, not again
        if should_stop():
            return False
        with open(self.log_file, "wb") as log:
            self.proc = subprocess.Popen(self.argv, stdin=subprocess.DEVNULL, stdout=log,
                                         stderr=subprocess.STDOUT, start_new_session=True)
        deadline = time.monotonic() + ready_timeout_s
        while READY not in self.log_text():
            if should_stop():
                return False
            if self.proc.poll() is not None:
                self._ended()
                raise StartupError(f"the DSP process exited with code {self.returncode} "
                                   f"before it was ready: {self.tail()}")
            if time.monotonic() > deadline:
                self.stop(timeout_s=5.0)
                raise StartupError(f"the DSP process was not ready within "
                                   f"{ready_timeout_s:g} s: {self.tail()}")
            time.sleep(_POLL_S)
        return True

    def running(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def stop(self, timeout_s: float = 15.0) -> int | None:
        """SIGINT (its controlled stop), SIGKILL if it has not exited in ``timeout_s``;
        then reap a segment it may have left. Returns its exit code."""
        proc = self.proc
        if proc is None:
            return None
        if proc.poll() is None:
            try:
                os.kill(proc.pid, signal.SIGINT)
                proc.wait(timeout_s)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(5.0)
            except ProcessLookupError:
                proc.wait(5.0)
        self._ended()
        return self.returncode

    def _ended(self) -> None:
        self.returncode = self.proc.wait()
        if self.reaped is None:
            try:      # a killed DSP leaves its segment: remove it (never a live one's)
                self.reaped = reap(self.instance, self._stale_ns)
            except StartupError:      # not ours to judge: leave it, the next DSP says why
                pass
            reap_lock(self.instance)  # and its instance lock (never a held one)

    def timing(self) -> dict | None:
        """The DSP's timing summary (loop and floor) it wrote when it stopped; None if it
        wrote none (killed, or not asked)."""
        try:
            return json.loads(self.timing_file.read_text())
        except (AttributeError, FileNotFoundError, ValueError):
            return None

    def log_text(self) -> str:
        try:
            return self.log_file.read_text(errors="replace")
        except FileNotFoundError:
            return ""

    def tail(self, lines: int = 6) -> str:
        text = self.log_text().strip().splitlines()
        return " | ".join(text[-lines:]) if text else "(it printed nothing)"
