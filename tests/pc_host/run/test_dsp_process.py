"""The launcher's DSP child: started from a config file, ready, stopped by PID, nothing left."""

from __future__ import annotations

import os

import pytest

from pc_host.run import DspProcess
from shared.config import config_to_toml, load_config
from shared.dpram import segment_path
from shared.errors import StartupError
from shared.realtime import RealtimeOptions

READY_TIMEOUT_S = 90.0        # imports and warm-up on a loaded 2-core machine


def _dsp(tmp_path, instance: str, log: str = "dsp.log", realtime=None) -> DspProcess:
    config = load_config(None, [f'dpram.instance="{instance}"'])
    path = tmp_path / "config.toml"
    path.write_text(config_to_toml(config))
    return DspProcess(path, tmp_path / log, config.dpram, timing_file=tmp_path / f"{log}.json",
                      realtime=realtime)


def test_start_ready_stop_leaves_no_process_and_no_segment(tmp_path):
    instance = f"t-launch-{os.getpid()}"
    dsp = _dsp(tmp_path, instance, realtime=RealtimeOptions(cpu_latency_us=0))
    try:
        dsp.start(READY_TIMEOUT_S)
        assert dsp.running()
        assert os.path.exists(segment_path(instance))
        assert dsp.stop() == 0
        assert not dsp.running()
        assert not os.path.exists(segment_path(instance))
        assert not os.path.exists(segment_path(instance) + ".bell")
        assert "servo:" in dsp.log_text()        # its timing summary, printed at the end
        assert "floor: a bare loop" in dsp.log_text()
        timing = dsp.timing()                     # and written as JSON for the run report
        assert timing["ticks"] > 0 and timing["lateness_ns"]["count"] == timing["ticks"]
        assert timing["floor"]["ticks"] == 1000   # 1 s of 1 ms wake-ups before ready
        rt = timing["realtime"]        # the latency request passed on: held, or said refused
        held = rt["cpu_latency_us"] == 0
        assert held != any(r.startswith("CPU latency 0 us") for r in rt["refused"])
    finally:
        dsp.stop(timeout_s=5.0)


def test_a_dsp_that_exits_before_ready_is_reported_with_its_words(tmp_path):
    instance = f"t-launch-dup-{os.getpid()}"
    first, second = _dsp(tmp_path, instance, "first.log"), _dsp(tmp_path, instance, "second.log")
    try:
        first.start(READY_TIMEOUT_S)
        with pytest.raises(StartupError, match="exited with code 1 before it was ready.*"
                                               "in use by PID"):
            second.start(READY_TIMEOUT_S)
        assert not second.running()
        assert os.path.exists(segment_path(instance))   # the first one's, left alone
    finally:
        second.stop(timeout_s=5.0)
        first.stop(timeout_s=5.0)
    assert not os.path.exists(segment_path(instance))


def test_a_dsp_that_ignores_sigint_is_killed_and_its_segment_reaped(tmp_path):
    instance = f"t-launch-kill-{os.getpid()}"
    dsp = _dsp(tmp_path, instance)
    try:
        dsp.start(READY_TIMEOUT_S)
        os.kill(dsp.pid, 19)                    # SIGSTOP: it cannot act on SIGINT
        code = dsp.stop(timeout_s=1.0)
        assert code == -9
        assert dsp.reaped is not None and "removed" in dsp.reaped
        assert dsp.timing() is None               # killed: it wrote none
        assert not os.path.exists(segment_path(instance))
    finally:
        dsp.stop(timeout_s=5.0)
