"""``spm pc``: exit codes and messages (against the fake DSP, in this process)."""

from __future__ import annotations

import os

from pc_host.cli import main
from shared.config import load_config
from tests.pc_host.host.fake_dsp import FakeDsp


def _args(name: str, *extra: str) -> list[str]:
    return ["pc", "--set", f"dpram.instance='pcc-{name}-{os.getpid()}'", "--set",
            "host.settle_s=0.05", "--no-telemetry", *extra]


def test_no_dsp_running_is_said_clearly_with_exit_2(capsys):
    assert main(_args("none", "--trajectory", "ptp:x=5mm,T=1")) == 2
    err = capsys.readouterr().err
    assert "no DSP is running for instance 'pcc-none-" in err and "spm dsp" in err


def test_an_infeasible_trajectory_gets_spm_checks_message_and_exit_1(capsys):
    args = _args("bad", "--trajectory", "ptp:x=150mm,T=0.2")
    with FakeDsp(load_config(None, args[2:5:2])) as dsp:
        code = main(args)
    err = capsys.readouterr().err
    assert code == 1
    assert "violation: " in err and "nothing was moved" in err
    assert main(["check", "ptp:x=150mm,T=0.2"]) == 1
    check_err = capsys.readouterr().err
    first = next(line for line in check_err.splitlines() if line.startswith("violation: "))
    assert first in err                     # the same message spm check gives
    assert dsp.commands == [] and dsp.popped == []


def test_a_short_run_ends_with_exit_0_and_tells_the_phases(capsys):
    args = _args("ok", "--trajectory", "ptp:x=5mm,T=0.3")
    with FakeDsp(load_config(None, args[2:5:2])) as dsp:
        code = main(args)
    out = capsys.readouterr().out
    assert code == 0, out
    assert dsp.error is None
    assert "approach ticks" in out and "track ticks" in out and "done" in out
