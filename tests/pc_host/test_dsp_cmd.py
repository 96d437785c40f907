"""``spm dsp`` hands every option to ``python -m dsp_node`` unchanged; ``spm run`` takes the
DSP process's real-time options."""

from __future__ import annotations

import sys

import pytest

from dsp_node._process import parser as dsp_parser
from pc_host.cli import build_parser
from pc_host.run import DspProcess
from shared.config import load_config
from shared.dsp_command import MODULE, command_of
from shared.realtime import RealtimeOptions


@pytest.mark.parametrize("argv", [
    [],
    ["--rt-priority", "0", "--no-mlock", "--cpu-latency-us", "-1"],
    ["--rt-priority", "80", "--cpu", "1", "--cpu-latency-us", "10", "--duration-s", "2.5",
     "--floor-s", "0", "--set", "dsp.period_ns=2000000", "--timing-json", "t.json"],
])
def test_dsp_argv_passes_every_option_through(argv):
    ours = build_parser().parse_args(["dsp", *argv])
    child = command_of(ours)
    assert child[:3] == [sys.executable, "-m", MODULE]
    theirs = dsp_parser().parse_args(child[3:])
    # Every option python -m dsp_node has (the docs give them as spm dsp's).
    keys = [a.dest for a in dsp_parser()._actions if a.dest != "help"]
    assert "timing_json" in keys and "cpu_latency_us" in keys
    for key in keys:
        assert hasattr(ours, key), f"spm dsp has no --{key.replace('_', '-')}"
        assert getattr(theirs, key) == getattr(ours, key), key


def test_the_launchers_dsp_gets_its_config_timing_file_and_real_time_options(tmp_path):
    options = RealtimeOptions(priority=0, mlock=False, cpu_latency_us=3)
    dsp = DspProcess(tmp_path / "c.toml", tmp_path / "dsp.log", load_config().dpram,
                     timing_file=tmp_path / "t.json", realtime=options)
    args = dsp_parser().parse_args(dsp.argv[3:])
    assert dsp.argv[:3] == [sys.executable, "-m", MODULE]
    assert (args.config, args.timing_json) == (str(tmp_path / "c.toml"), str(tmp_path / "t.json"))
    assert (args.rt_priority, args.no_mlock, args.cpu_latency_us) == (0, True, 3)


def test_spm_run_takes_the_dsps_real_time_options():
    from shared.realtime import options_of

    args = build_parser().parse_args(["run", "--rt-priority", "0", "--no-mlock",
                                      "--cpu-latency-us", "5", "--cpu", "1"])
    assert options_of(args) == RealtimeOptions(priority=0, cpu=1, mlock=False,
                                               cpu_latency_us=5)
    assert options_of(build_parser().parse_args(["run"])) == RealtimeOptions()
