"""``spm dsp`` + ``spm pc`` as two processes: a short trajectory to the end, nothing left.

The real DSP (simulated board, real time) and the real PC, each its own process, by PID;
every wait bounded, every process stopped in ``finally``. A fault of the DSP fails the test
with the PC's output, which names it.
"""

from __future__ import annotations

import os
import re
import signal

from shared.config import load_config
from shared.dpram import segment_path
from tests.processes import kill, kill_dsp, spawn_cli, wait_for_line

READY_TIMEOUT_S = 90.0       # imports and the DSP's warm-up on a loaded 2-core machine
RUN_TIMEOUT_S = 90.0
HEARTBEAT_TIMEOUT_S = load_config(None, []).dpram.heartbeat_timeout_s     # the default, s


def test_spm_dsp_and_spm_pc_run_a_trajectory_to_the_end_and_leave_nothing():
    instance = f"two-{os.getpid()}"
    # The DSP runs at the ordinary priority here (--rt-priority 0): on a loaded 2-core VM its
    # ticks were seen more than the default board watchdog (50 ms) late, which faulted it.
    # What this test is about is the two processes, not the watchdog: a watchdog as long as
    # the heartbeat timeout (a stall that long is a lost peer anyway); an OVERRUN warning may
    # be latched (and named), a HOLD resumed by the PC ([host] max_resumes).
    sets = ["--set", f"dpram.instance='{instance}'", "--set", "host.settle_s=0.1",
            "--set", f"hal.watchdog.timeout_s={HEARTBEAT_TIMEOUT_S}"]
    dsp = spawn_cli("dsp", "--rt-priority", "0", "--no-mlock", *sets)
    pc = None
    try:
        wait_for_line(dsp.stderr, "ready", READY_TIMEOUT_S)
        pc = spawn_cli("pc", *sets, "--no-telemetry", "--trajectory", "ptp:x=5mm,T=0.5")
        out, err = pc.communicate(timeout=RUN_TIMEOUT_S)
        assert pc.returncode == 0, out + err
        # Ran to the end, the DSP at rest (an OVERRUN warning, a VM stall, may be named).
        assert re.search(r"^done\b.*\(DSP IDLE", out, re.M), out + err
        assert dsp.poll() is None                        # and still up for the next PC
        dsp.send_signal(signal.SIGINT)
        dsp_out, dsp_err = dsp.communicate(timeout=20)
        assert dsp.returncode == 0, dsp_out + dsp_err
        assert "ticks served" in dsp_out
    finally:
        kill(pc)
        kill_dsp(dsp, instance)
    assert not os.path.exists(segment_path(instance))            # its creator removed it
    assert not os.path.exists(segment_path(instance) + ".bell")
