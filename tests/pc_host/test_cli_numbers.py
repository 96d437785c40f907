"""Command-line numbers are judged as configuration values are (shared.options): every
numeric option of every command is one NumberOption, and any text given to it is either a
finite value in its range or one clear error (exit 2, the option, what was found and what
was expected), never a traceback; a --duration that would track nothing or more than the
trajectory is refused before anything runs. Fuzzed with hypothesis, bounded."""

from __future__ import annotations

import argparse
import contextlib
import io
import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dsp_node._process import parser as dsp_parser
from pc_host.cli import build_parser, main
from shared.options import NumberOption

FUZZ = settings(max_examples=80, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow])

# The positional arguments a command needs besides the option under test.
_POSITIONAL = {"ik": ["paper"], "check": ["paper"], "dynamics": ["paper"], "fk": ["x.csv"]}


def _numeric_options():
    """(command, flag, the NumberOption, dest) of every number any command takes, found by
    walking the parsers: a number option added without a NumberOption fails below."""
    found, plain = [], []

    def walk(parser, path):
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for name, sub in action.choices.items():
                    walk(sub, [*path, name])
            elif action.type in (float, int):
                plain.append((" ".join(path), action.option_strings))
            elif isinstance(getattr(action.type, "__self__", None), NumberOption):
                for flag in action.option_strings:
                    found.append((" ".join(path), flag, action.type.__self__, action.dest))

    walk(build_parser(), [])
    walk(dsp_parser(), ["python -m dsp_node"])
    return found, plain


OPTIONS, PLAIN = _numeric_options()


def test_every_numeric_option_of_every_command_is_one_declared_option():
    assert not PLAIN, f"numbers without a range or unit: {PLAIN}"
    flags = {(cmd, flag) for cmd, flag, _, _ in OPTIONS}
    for cmd in ("run", "sim", "pc", "monitor", "dsp"):
        assert (cmd, "--duration") in flags, cmd         # one name for it everywhere
    assert ("dsp", "--duration-s") in flags              # the old name, hidden
    assert ("check", "--rate-hz") in flags and ("dsp", "--floor-s") in flags


def _parse(cmd: str, flag: str, text: str):
    if cmd.startswith("python -m dsp_node"):
        return dsp_parser().parse_args([f"{flag}={text}"])
    words = cmd.split()
    return build_parser().parse_args([*words, f"{flag}={text}",
                                      *_POSITIONAL.get(words[-1], [])])


_TEXT = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.sampled_from(["-1", "0", "-0", "nan", "inf", "-inf", "1e-9", "1e12", "1e400", "1e308",
                     "", " ", "abc", "1,5", "0x10", "1_000", "5e-324", "10 s"]),
    st.integers(min_value=-10**30, max_value=10**30).map(str),
    st.text(max_size=8),
)


@FUZZ
@given(option=st.sampled_from(OPTIONS), text=_TEXT)
def test_a_number_is_in_range_or_one_clear_error(option, text):
    cmd, flag, number, dest = option
    stderr = io.StringIO()
    try:
        with contextlib.redirect_stderr(stderr):
            args = _parse(cmd, flag, text)
    except SystemExit as exc:
        assert exc.code == 2
        err = stderr.getvalue().strip().splitlines()[-1]
        assert f"argument {flag}: found {text!r}, expected {number.expected()}" in err
        return
    value = getattr(args, dest)
    assert isinstance(value, float) and math.isfinite(value)
    spec = number.spec
    assert (spec.gt is None or value > spec.gt) and (spec.ge is None or value >= spec.ge)
    assert (spec.le is None or value <= spec.le) and (spec.lt is None or value < spec.lt)


@pytest.mark.parametrize("argv, expected", [
    (["sim", "--duration", "1e-9"], "--duration: found 1e-09 s, expected at least one servo "
                                    "period, 0.001 s (dsp.period_ns)"),
    (["run", "--duration", "0.0005"], "at least one servo period"),
    (["sim", "--duration", "12"], "--duration: found 12.0 s, expected at most the 11.8 s of "
                                  "paper that are tracked (its window: 0.2..12 s"),
    (["pc", "--trajectory", "ptp:x=1mm,T=1", "--duration", "1.5"],
     "expected at most the 1 s of ptp"),
    (["sim", "--step", "--duration", "14"], "at most the 13 s of paper that are tracked (from "
                                           "its time 0, --step"),
])
def test_a_duration_that_tracks_nothing_or_more_than_there_is_is_refused(argv, expected,
                                                                        capsys, tmp_path):
    assert main([*argv, "--out", str(tmp_path / "run")] if argv[0] != "pc" else argv) == 2
    err = capsys.readouterr().err
    assert expected in err and "Traceback" not in err
    assert not (tmp_path / "run").exists()          # refused before a run folder is made


def test_the_dsp_takes_its_old_duration_spelling_and_judges_it():
    assert dsp_parser().parse_args(["--duration-s", "2.5"]).duration_s == 2.5
    assert dsp_parser().parse_args(["--duration", "2.5"]).duration_s == 2.5
    with pytest.raises(SystemExit):
        dsp_parser().parse_args(["--duration-s", "nan"])
    with pytest.raises(SystemExit):
        dsp_parser().parse_args(["--floor-s", "-1"])
