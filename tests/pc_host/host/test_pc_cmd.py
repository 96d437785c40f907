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
                  max_error_m={"approach": 0.01274, "track": 0.0}, last_tick=300,
                  telemetry_read=290)
    assert phase_lines(r) == ("approach ticks 10..510 (stopped at tick 300: max |e| so far "
                              "12.740 mm, not a result), track ticks 511..2511 (not reached)")
    done = RunReport(outcome="done", phases={"track": [511, 2511]},
                     max_error_m={"track": 0.0001}, last_tick=2490, telemetry_read=2480)
    assert phase_lines(done) == "track ticks 511..2511 (max |e| 0.100 mm)"


def test_a_dsp_that_stops_beating_leaves_no_zero_as_a_result(capsys):
    """Issue 17 part 6: a DSP killed under spm pc printed max |e| 0.000 mm, model age 0 and
    CPU 0 % as if measured. What was measured up to the loss is shown, the rest is said to be
    unknown, and the DSP's state is its last word, not a state it is in."""
    args = _args("gone", "--trajectory", "ptp:x=5mm,T=2", "--set",
                 "dpram.heartbeat_timeout_s=0.2")
    # Frozen well into the approach (the PC's model, feedback and telemetry already flow).
    with FakeDsp(load_config(None, args[2:5:2] + args[-1:]), freeze_at_run_tick=400,
                 start_pose=[0.004, 0, 0, 0, 0, 0], gain=0.5) as dsp:   # an approach that lags
        code = main(args)
    captured = capsys.readouterr()
    out, err = (" ".join(text.split()) for text in (captured.out, captured.err))  # unwrapped
    assert dsp.error is None and code == 1
    assert "spm pc: the DSP stopped (no heartbeat) (DSP state unknown, its last word " \
           "RUNNING)" in err
    assert "the DSP stopped beating after tick " in out and "what it did after is unknown" \
        in out
    assert "0.000 mm" not in out and "CPU 0.0 %" not in out
    assert "not a result" in out and "(not reached)" in out
    assert "model age at the DSP: median" in out      # measured up to the loss
    assert "lost since the attach" in out
    assert "faults: none" in out


def test_figures_never_measured_are_said_unknown_not_zero():
    from pc_host.cli._pc_cmd import figure_lines, phase_lines
    from pc_host.host import RunReport

    never = RunReport(outcome="the DSP is in FAULT", exit_code=1)
    assert figure_lines(never) == [
        "model cycle: unknown (no model computed); model age at the DSP: unknown (no "
        "telemetry row of a running model read)",
        "CPU unknown (the run never looped); telemetry: none read"]
    unread = RunReport(outcome="done", phases={"track": [0, 10]}, max_error_m={"track": 0.0},
                       last_tick=10)
    assert phase_lines(unread) == "track ticks 0..10 (max |e| unknown: no telemetry read)"
