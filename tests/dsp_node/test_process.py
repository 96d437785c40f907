"""``spm dsp`` as a process: SIGINT stops it with no process and no segment left; with its
PC killed it stops by itself. Every process is stopped in ``finally``; every wait bounded."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from shared.dpram import segment_path
from tests.processes import spawn_cli, wait_for_line

READY_TIMEOUT_S = 60.0       # imports and warm-up on a loaded 2-core machine


def _start_dsp(repo_root, instance: str, *extra: str):
    return spawn_cli("dsp", "--rt-priority", "0", "--no-mlock",
                     "--set", f'dpram.instance="{instance}"', *extra, cwd=repo_root)


def _stop(proc: subprocess.Popen, instance: str) -> None:
    """Kill the DSP if it still runs, then remove what a killed one leaves: its segment and
    doorbell (the instance name is this test's own, so nothing else is touched)."""
    if proc.poll() is None:
        proc.kill()
    proc.wait(10)
    for path in (segment_path(instance), segment_path(instance) + ".bell"):
        try:
            os.unlink(path)
        except FileNotFoundError:
            pass


def test_sigint_stops_with_no_process_and_no_segment(repo_root):
    instance = f"t-dsp-int-{os.getpid()}"
    dsp = _start_dsp(repo_root, instance)
    try:
        wait_for_line(dsp.stderr, "ready", READY_TIMEOUT_S)
        assert os.path.exists(segment_path(instance))
        time.sleep(0.3)
        dsp.send_signal(signal.SIGINT)
        out, err = dsp.communicate(timeout=15)
        assert dsp.returncode == 0, err
        assert "ticks served" in out and "lateness" in out and "compute" in out
        assert not os.path.exists(segment_path(instance))
        assert not os.path.exists(segment_path(instance) + ".bell")
    finally:
        _stop(dsp, instance)


@pytest.mark.parametrize("orphan_s", [1.0])
def test_killed_pc_makes_the_dsp_stop_by_itself(repo_root, orphan_s):
    instance = f"t-dsp-pc-{os.getpid()}"
    dsp = _start_dsp(repo_root, instance, "--set", f"supervisor.orphan_timeout_s={orphan_s}")
    pc = None
    try:
        wait_for_line(dsp.stderr, "ready", READY_TIMEOUT_S)
        pc = subprocess.Popen([sys.executable, "-m", "tests.dsp_node.fake_pc", instance],
                              cwd=repo_root, env={**os.environ, "PYTHONPATH": str(repo_root)},
                              stdout=subprocess.PIPE, text=True)
        wait_for_line(pc.stdout, "armed", 30)
        pc.kill()
        pc.wait(10)
        killed = time.monotonic()
        # heartbeat timeout (1 s) + orphan timeout + the controlled stop: well inside 10 s
        out, err = dsp.communicate(timeout=10)
        took = time.monotonic() - killed
        assert dsp.returncode == 1, err        # a self-stop on a lost peer: not a SIGINT's 0
        assert "stopping by itself" in err
        assert took < 10
        assert not os.path.exists(segment_path(instance))
    finally:
        if pc is not None and pc.poll() is None:
            pc.kill()
        if pc is not None:
            pc.wait(10)
        _stop(dsp, instance)


def test_bad_configuration_is_refused_before_the_dsp_starts(repo_root):
    proc = subprocess.run([sys.executable, "-m", "pc_host.cli", "dsp", "--set",
                           "control.lambda_rad_s=-1"], cwd=repo_root,
                          env={**os.environ, "PYTHONPATH": str(repo_root)},
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert "control.lambda_rad_s" in proc.stderr and "ready" not in proc.stderr
