"""``spm dsp`` + ``spm pc`` as two processes: a short trajectory to the end, nothing left.

The real DSP (simulated board, real time) and the real PC, each its own process, by PID;
every wait bounded, every process stopped in ``finally``. A fault of the DSP fails the test
with the PC's output, which names it.
"""

from __future__ import annotations

import os
import re
import signal
import time

import pytest

from shared.config import load_config
from shared.dpram import segment_path
from tests.processes import finished, kill, kill_dsp, spawn_cli, wait_for_line

# The DSP's start (imports, the board's homing, the kernels' warm-up, its 1 s floor): 53 s at
# load 8 on this 2-core VM, over 90 s at load 19; the PC's start and the run within RUN.
READY_TIMEOUT_S = 240.0
RUN_TIMEOUT_S = 90.0
# A test here may take that long (more than the suite's 120 s per test): the DSP's start, the
# PC's start and run (two waits), the DSP's stop (20 s) and a margin.
TEST_TIMEOUT_S = READY_TIMEOUT_S + 2 * RUN_TIMEOUT_S + 20 + 30
STALL_S = 0.2               # the PC stopped this long mid-track (issue 18's target), s
HEARTBEAT_TIMEOUT_S = load_config(None, []).dpram.heartbeat_timeout_s     # the default, s


def one_line(out: str) -> str:
    """``out`` with every run of white space one space: the console wraps its lines at its
    width when stdout is a pipe ('done (resumed from 2 HOLDs: ...) \\n(DSP IDLE' was missed)."""
    return " ".join(out.split())


@pytest.fixture(scope="module", autouse=True)
def kernels_compiled():
    """The compiled kernels of both processes in the checkout's cache before any child is
    timed: a cold cache (a kernel source edited) took longer than the 90 s the ready wait had
    to compile in the spawned DSP at load 7; loading them takes seconds."""
    import dsp_node._process  # noqa: F401 - compiles (or loads) the servo's and board's kernels
    import pc_host.host  # noqa: F401 - and the PC's (FK, dynamics)


@pytest.mark.timeout(TEST_TIMEOUT_S)
def test_spm_dsp_and_spm_pc_run_a_trajectory_to_the_end_and_leave_nothing():
    instance = f"two-{os.getpid()}"
    # The DSP at its real-time priority where permitted (as spm run starts it): at the
    # ordinary one it got so little CPU at load 15 (7 models in a run) that the simulated
    # board's catch-up tripped STROKE_LIMIT in the approach. Ticks were seen more than the
    # default board watchdog (50 ms) late here (this VM loses both vCPUs for ~100 ms at a
    # time): what this test is about is the two processes, not the watchdog: a watchdog as
    # long as the heartbeat timeout (a stall that long is a lost peer anyway); an OVERRUN
    # warning may be latched (and named), a HOLD resumed by the PC ([host] max_resumes).
    sets = ["--set", f"dpram.instance='{instance}'", "--set", "host.settle_s=0.1",
            "--set", f"hal.watchdog.timeout_s={HEARTBEAT_TIMEOUT_S}"]
    dsp = spawn_cli("dsp", "--no-mlock", *sets)
    pc = None
    try:
        wait_for_line(dsp.stderr, "ready", READY_TIMEOUT_S)
        pc = spawn_cli("pc", *sets, "--no-telemetry", "--trajectory", "ptp:x=5mm,T=0.5")
        out, err = pc.communicate(timeout=RUN_TIMEOUT_S)
        assert pc.returncode == 0, out + err
        # Ran to the end, the DSP at rest (an OVERRUN warning, a VM stall, may be named).
        assert re.search(r"(^| )done\b.*?\(DSP IDLE", one_line(out)), out + err
        assert dsp.poll() is None                        # and still up for the next PC
        dsp.send_signal(signal.SIGINT)
        dsp_out, dsp_err = dsp.communicate(timeout=20)
        assert dsp.returncode == 0, dsp_out + dsp_err
        assert "ticks served" in dsp_out
        # Its life's faults and, apart, its warnings, each on a line (none, or by name).
        assert re.search(r"^faults: (none$|[A-Z_]+)", dsp_out, re.M), dsp_out
        assert re.search(r"^warnings(: none| \(latched, the servo went on\): [A-Z_, ]+)$",
                         dsp_out, re.M), dsp_out
    finally:
        kill(pc)
        kill_dsp(dsp, instance)
    assert not os.path.exists(segment_path(instance))            # its creator removed it
    assert not os.path.exists(segment_path(instance) + ".bell")


@pytest.mark.slow
@pytest.mark.timeout(TEST_TIMEOUT_S)
def test_a_pc_stopped_mid_track_for_200_ms_completes_the_run_and_reports_the_stall():
    """SIGSTOP of the PC for 200 ms (issue 18's target) while it tracks: the run completes
    (exit 0, 'done'), the stall in the PC's report; whether the DSP held meanwhile depends on
    how many ticks it served in those 200 ms (a starved DSP counts the model's age in ticks
    served): a HOLD, if any, on the model's age or the FIFO, resumed. The DSP as above."""
    instance = f"stall-{os.getpid()}"
    stall_s = STALL_S
    # This VM's own ~100 ms losses of both vCPUs hold the DSP too (MODEL_TOO_OLD at 0.1 s):
    # 4 HOLDs in one 3 s run at load 15, one more than the default max_resumes.
    sets = ["--set", f"dpram.instance='{instance}'", "--set", "host.settle_s=0.1",
            "--set", f"hal.watchdog.timeout_s={HEARTBEAT_TIMEOUT_S}",
            "--set", "host.max_resumes=20"]
    dsp = spawn_cli("dsp", "--no-mlock", *sets)
    pc = None
    try:
        wait_for_line(dsp.stderr, "ready", READY_TIMEOUT_S)
        pc = spawn_cli("pc", *sets, "--no-telemetry", "--trajectory", "ptp:x=5mm,T=3")
        lines: list[str] = []
        wait_for_line(pc.stdout, "running", RUN_TIMEOUT_S, lines)
        time.sleep(1.0)                  # past the approach (0.5 s or more) and the settle
        os.kill(pc.pid, signal.SIGSTOP)
        time.sleep(stall_s)
        os.kill(pc.pid, signal.SIGCONT)
        code, out, err = finished(pc, RUN_TIMEOUT_S)
        out = "\n".join(lines) + "\n" + out
        assert code == 0, out + err
        flat = one_line(out)
        assert re.search(r"(^| )done( \(resumed from \d+ HOLDs?: [^)]*\))? \(DSP IDLE", flat), (
            out + err)
        for cause in re.findall(r"went to HOLD \(([A-Z_, ]+)\)", flat):
            assert set(cause.split(", ")) <= {"MODEL_TOO_OLD", "FIFO_UNDERFLOW"}, out + err
        gap = re.search(r"PC loop: (\d+) stalls > 20 ms, longest gap (\d+) ms", flat)
        assert gap and int(gap[1]) >= 1, out + err
        # The gap the PC saw holds the stop, less at most one sleep on the bell.
        assert int(gap[2]) >= 1e3 * (stall_s - load_config(None, []).host.wake_timeout_s), (
            out + err)
    finally:
        kill(pc)
        dsp.send_signal(signal.SIGINT)
        finished(dsp, 20)
        kill_dsp(dsp, instance)
    assert not os.path.exists(segment_path(instance))
