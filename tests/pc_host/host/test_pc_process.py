"""``spm pc`` as its own process against a fake DSP process: SIGINT stops it at rest."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

from shared.dpram import segment_path
from tests.conftest import REPO

# The fake DSP outlives the test (the suite's 120 s per test; terminated at its end): with 20 s
# it had ended by itself at load 15 while the PC was still starting ('assert dsp.poll() is
# None' failed). Its start (imports) and the segment's creation within START_S.
DSP_LIFE_S = 120
START_S = 60.0


def _spawn(*args: str) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(REPO), "PYTHONUNBUFFERED": "1"}
    return subprocess.Popen([sys.executable, "-m", *args], cwd=REPO, env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def _stop(p: subprocess.Popen) -> None:
    if p.poll() is None:
        p.kill()
    p.communicate(timeout=10)


def test_sigint_brings_the_platform_to_rest_and_exits_0():
    instance = f"pcp-{os.getpid()}"
    sets = ["--set", f"dpram.instance='{instance}'"]
    dsp = _spawn("tests.pc_host.host.fake_dsp", *sets, "--seconds", str(DSP_LIFE_S))
    pc = None
    try:
        for _ in range(int(START_S / 0.01)):         # bounded: START_S for the segment
            if os.path.exists(segment_path(instance)):
                break
            time.sleep(0.01)
        pc = _spawn("pc_host.cli", "pc", *sets, "--no-telemetry", "--trajectory",
                    "ptp:x=5mm,T=10")
        line = ""
        for _ in range(200):                         # bounded: the first line, "running ..."
            line = pc.stdout.readline()
            if line.startswith("running") or not line:
                break
        assert line.startswith("running"), line + pc.stderr.read()
        time.sleep(0.2)
        pc.send_signal(signal.SIGINT)
        out, err = pc.communicate(timeout=20)
        assert pc.returncode == 130, out + err     # interrupted, at rest
        assert "stopped on request (DSP IDLE)" in out
        assert dsp.poll() is None                    # the DSP stays up for the next PC
    finally:
        if pc is not None:
            _stop(pc)
        dsp.terminate()
        try:
            dsp.wait(10)
        finally:
            _stop(dsp)
    assert not os.path.exists(segment_path(instance))   # its creator removed it
