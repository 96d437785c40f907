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


def test_another_pc_attached_is_named_with_its_pid_not_called_no_dsp(capsys):
    """The PC side held by a live process (here the test's parent, beating now) is another
    PC: say so with its PID, not "no DSP is running"."""
    from shared.clock import now_ns
    from shared.dpram import Side
    from shared.dpram._map import HEARTBEAT_NS, PID
    from shared.dpram._segment import side_words

    args = _args("held", "--trajectory", "ptp:x=5mm,T=0.3")
    with FakeDsp(load_config(None, args[2:5:2])) as dsp:
        seg = dsp.dp.segment
        with side_words(seg.buf, seg.map, Side.PC) as words:
            words[PID], words[HEARTBEAT_NS] = os.getppid(), now_ns()
        code = main(args)
        with side_words(seg.buf, seg.map, Side.PC) as words:
            words[PID] = 0
    err = capsys.readouterr().err
    assert code == 2
    assert "cannot attach to the DSP of instance 'pcc-held-" in err
    assert f"the pc side is held by PID {os.getppid()}" in err and "no DSP" not in err


def test_a_phase_the_run_stopped_in_is_not_shown_as_a_result():
    from pc_host.cli._pc_cmd import phase_lines
    from pc_host.host import RunReport

    r = RunReport(outcome="stopped on request", phases={"approach": [10, 510],
                                                         "track": [511, 2511]},
                  max_error_m={"approach": 0.01274, "track": 0.0}, last_tick=300)
    assert phase_lines(r) == ("approach ticks 10..510 (stopped at tick 300: max |e| so far "
                              "12.740 mm, not a result), track ticks 511..2511 (not reached)")
    done = RunReport(outcome="done", phases={"track": [511, 2511]},
                     max_error_m={"track": 0.0001}, last_tick=2490)
    assert phase_lines(done) == "track ticks 511..2511 (max |e| 0.100 mm)"
