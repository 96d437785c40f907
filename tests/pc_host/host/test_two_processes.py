"""``spm dsp`` + ``spm pc`` as two processes: a short trajectory to the end, nothing left.

The real DSP (simulated board, real time) and the real PC, each its own process, by PID;
every wait bounded, every process stopped in ``finally``. A fault of the DSP fails the test
with the PC's output, which names it.
"""

from __future__ import annotations

import os
import select
import signal
import subprocess
import sys
import time

from shared.dpram import segment_path
from tests.conftest import REPO

READY_TIMEOUT_S = 90.0       # imports and the DSP's warm-up on a loaded 2-core machine
RUN_TIMEOUT_S = 90.0


def _spawn(*args: str) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(REPO), "PYTHONUNBUFFERED": "1"}
    return subprocess.Popen([sys.executable, "-m", "pc_host.cli", *args], cwd=REPO, env=env,
                            text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def _wait_for_line(stream, word: str, timeout_s: float) -> str:
    end, seen = time.monotonic() + timeout_s, []
    while time.monotonic() < end:
        ready, _, _ = select.select([stream], [], [], max(0.0, end - time.monotonic()))
        if not ready:
            break
        line = stream.readline()
        if not line:
            break
        seen.append(line)
        if word in line:
            return line
    raise AssertionError(f"no {word!r} within {timeout_s} s; got: {''.join(seen)!r}")


def _kill(p: subprocess.Popen | None) -> None:
    if p is not None and p.poll() is None:
        p.kill()
    if p is not None:
        p.communicate(timeout=10)


def test_spm_dsp_and_spm_pc_run_a_trajectory_to_the_end_and_leave_nothing():
    instance = f"two-{os.getpid()}"
    # The board's default 5 ms watchdog: this VM's stalls (up to ~140 ms) fault the DSP within
    # seconds, even in IDLE (the helper "dspfast" works on that); 0.2 s keeps this test about
    # the two processes. An OVERRUN warning may still be latched (and named).
    sets = ["--set", f"dpram.instance='{instance}'", "--set", "host.settle_s=0.1",
            "--set", "hal.watchdog.timeout_s=0.2"]
    dsp = _spawn("dsp", "--rt-priority", "0", "--no-mlock", *sets)
    pc = None
    try:
        _wait_for_line(dsp.stderr, "ready", READY_TIMEOUT_S)
        pc = _spawn("pc", *sets, "--no-telemetry", "--trajectory", "ptp:x=5mm,T=0.5")
        out, err = pc.communicate(timeout=RUN_TIMEOUT_S)
        assert pc.returncode == 0, out + err
        # Ran to the end, the DSP at rest (an OVERRUN warning, a VM stall, may be named).
        assert "done (DSP IDLE" in out, out + err
        assert dsp.poll() is None                        # and still up for the next PC
        dsp.send_signal(signal.SIGINT)
        dsp_out, dsp_err = dsp.communicate(timeout=20)
        assert dsp.returncode == 0, dsp_out + dsp_err
        assert "ticks served" in dsp_out
    finally:
        _kill(pc)
        _kill(dsp)
    assert not os.path.exists(segment_path(instance))            # its creator removed it
    assert not os.path.exists(segment_path(instance) + ".bell")
