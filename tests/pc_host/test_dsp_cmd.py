"""``spm dsp`` hands every option to ``python -m dsp_node`` unchanged."""

from __future__ import annotations

import sys

import pytest

from dsp_node._process import parser as dsp_parser
from pc_host.cli import build_parser
from pc_host.cli._dsp_cmd import dsp_argv
from pc_host.run._dsp_process import MODULE


@pytest.mark.parametrize("argv", [
    [],
    ["--rt-priority", "0", "--no-mlock", "--cpu-latency-us", "-1"],
    ["--rt-priority", "80", "--cpu", "1", "--cpu-latency-us", "10", "--duration-s", "2.5",
     "--floor-s", "0", "--set", "dsp.period_ns=2000000"],
])
def test_dsp_argv_passes_every_option_through(argv):
    ours = build_parser().parse_args(["dsp", *argv])
    child = dsp_argv(ours)
    assert child[:3] == [sys.executable, "-m", MODULE]
    theirs = dsp_parser().parse_args(child[3:])
    for key in ("rt_priority", "cpu", "no_mlock", "cpu_latency_us", "duration_s", "floor_s",
                "overrides", "config"):
        assert getattr(theirs, key) == getattr(ours, key), key
