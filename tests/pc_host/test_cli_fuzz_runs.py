"""The commands that run (spm run, sim, pc) under fuzzed numbers and trajectory values:
"one clear error, never a traceback, never exit 0 for nothing" (issue 19 parts 1 and 3).

Parsing alone is fuzzed in test_cli_numbers.py and the trajectory bounds through check, ik
and dynamics in test_trajectory_bounds.py; here: a --duration that parses is judged against
the run (at least one servo period, at most the span tracked) for every trajectory kind and
--step, and a trajectory value beyond its physical bound is refused by run, sim and pc before
anything starts (no run folder, no segment). Bounded: nothing here runs a motion."""

from __future__ import annotations

import contextlib
import io
import os
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pc_host.cli import build_parser, main
from pc_host.cli._common import config_from_args, tracked_duration
from pc_host.host import tracking_window
from pc_host.trajectory import load_trajectory
from pc_host.trajectory._bounds import ANGLE_MAX_RAD, POSITION_MAX_M
from shared.errors import ConfigError
from shared.names import POSE_AXES

FUZZ = settings(max_examples=60, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow])

_DURATION = st.one_of(
    st.floats(min_value=1e-12, max_value=1e8, allow_nan=False).map(repr),
    st.sampled_from(["1e-9", "0.0005", "0.001", "0.0010000001", "0.999", "1", "1.0000001",
                     "11.8", "11.800001", "13", "13.0001", "1e7", "5e-324"]),
)


@FUZZ
@given(cmd=st.sampled_from(["run", "sim", "pc"]),
       spec=st.sampled_from(["paper", "paper-smooth", "ptp:x=1mm,T=1", "ptp:z=5mm,T=0.05"]),
       step=st.booleans(), text=_DURATION)
def test_a_duration_that_parses_tracks_something_and_no_more_or_is_refused(cmd, spec, step,
                                                                        text):
    argv = [cmd, "--trajectory", spec, "--duration", text] + (["--step"] if step else [])
    with contextlib.redirect_stderr(io.StringIO()):
        try:
            args = build_parser().parse_args(argv)
        except SystemExit as exc:           # the static range: test_cli_numbers' business
            assert exc.code == 2
            return
    config = config_from_args(args)
    traj = load_trajectory(spec)
    t0, t1 = (0.0, traj.duration_s) if step else tracking_window(traj)
    period_s = config.dsp.period_ns * 1e-9
    try:
        value = tracked_duration(args, config, traj)
    except ConfigError as exc:
        message = str(exc)
        assert "--duration: found" in message and "expected" in message
        assert message.count("\n") <= 2, message        # one problem, one line
        assert args.duration < period_s or args.duration > (t1 - t0)
        return
    assert period_s <= value <= (t1 - t0) * (1 + 1e-12)   # something, and no more


def _csv(value: float, row: int, axis: int) -> str:
    rows = [[0.0] * 6 for _ in range(3)]
    rows[row][axis] = value
    return "t,x,y,z,alpha,beta,gamma\n" + "".join(
        f"{t!r}," + ",".join(repr(v) for v in rows[k]) + "\n"
        for k, t in enumerate([0.0, 0.5, 1.0]))


def _beyond(axis_bound: float):
    """Finite values beyond a bound, both signs, up to the largest float."""
    return st.floats(min_value=axis_bound * (1 + 1e-9), max_value=1.7976931348623157e308,
                     allow_nan=False, allow_infinity=False).flatmap(
        lambda v: st.sampled_from([v, -v]))


@FUZZ
@given(data=st.data(), row=st.integers(0, 2), axis=st.integers(0, 5),
       cmd=st.sampled_from(["run", "sim", "pc"]))
def test_a_value_beyond_its_bound_is_refused_by_the_commands_that_run(data, row, axis, cmd):
    bound = POSITION_MAX_M if axis < 3 else ANGLE_MAX_RAD
    value = data.draw(_beyond(bound))
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "traj.csv"
        path.write_text(_csv(value, row, axis))
        out = Path(folder) / "run"
        argv = [cmd, "--trajectory", str(path), "--set", f"dpram.instance='fuzz-{os.getpid()}'"]
        argv += ["--no-telemetry"] if cmd != "sim" else []
        argv += ["--out", str(out)] if cmd != "pc" else []
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            code = main(argv)                   # a traceback fails the test
        text = err.getvalue()
        assert code == 2, text
        assert f"row {row + 2} (t = " in text and f"column {POSE_AXES[axis]!r}: found" in text
        assert "physical bound" in text and "Traceback" not in text
        assert not out.exists()                 # refused before a run folder is made
        assert not os.path.exists(f"/dev/shm/spm-fuzz-{os.getpid()}")


# ---------------------------------------------------------------- -o onto what is not a file

def _device(tmp_path: Path, name: str, minor: int) -> Path:
    """A character device made here (Linux's 1, 3: null; 1, 7: full), or a skip saying why."""
    import stat

    path = tmp_path / name
    try:
        os.mknod(path, stat.S_IFCHR | 0o666, os.makedev(1, minor))
    except (PermissionError, AttributeError) as exc:
        pytest.skip(f"cannot make a character device here ({exc}): needs root on Linux")
    return path


@pytest.mark.parametrize("command", [["ik", "ptp:x=1mm,T=0.05"],
                                     ["dynamics", "ptp:x=1mm,T=0.05"]])
def test_a_command_writes_a_device_as_it_is_and_names_a_full_one(command, tmp_path, capsys):
    import stat

    null = _device(tmp_path, "null", 3)
    assert main([*command, "-o", str(null)]) == 0, capsys.readouterr().err
    assert stat.S_ISCHR(null.stat().st_mode) and sorted(os.listdir(tmp_path)) == ["null"]
    full = _device(tmp_path, "full", 7)
    assert main([*command, "-o", str(full)]) == 1       # the machine's, not bad input
    err = capsys.readouterr().err
    assert f"{full}: No space left on device" in err and "Traceback" not in err
    assert stat.S_ISCHR(full.stat().st_mode)
    assert sorted(os.listdir(tmp_path)) == ["full", "null"]     # no temporary left


def test_a_command_writes_into_a_fifo_as_it_is(tmp_path, capsys):
    import stat
    import threading

    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    got: list[bytes] = []

    def read():
        with open(fifo, "rb") as f:         # blocks until the writer opens it
            got.append(f.read())
    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    assert main(["ik", "ptp:x=1mm,T=0.05", "-o", str(fifo)]) == 0, capsys.readouterr().err
    reader.join(30)
    assert not reader.is_alive() and got and got[0].startswith(b"t,")
    assert stat.S_ISFIFO(fifo.stat().st_mode) and os.listdir(tmp_path) == ["fifo"]


def test_a_directory_or_socket_as_output_is_refused_by_name(tmp_path, capsys):
    import socket

    assert main(["ik", "ptp:x=1mm,T=0.05", "-o", str(tmp_path)]) == 2
    assert str(tmp_path) in capsys.readouterr().err
    sock_path = tmp_path / "sock"
    with socket.socket(socket.AF_UNIX) as sock:
        sock.bind(str(sock_path))
        assert main(["ik", "ptp:x=1mm,T=0.05", "-o", str(sock_path)]) == 2
    err = capsys.readouterr().err
    assert str(sock_path) in err and "Traceback" not in err


# ---------------------------------------------------------------- every command, through main

_POSITIONAL = {"ik": ["paper"], "check": ["paper"], "dynamics": ["paper"]}
_BAD = st.one_of(st.sampled_from(["-1", "0", "nan", "inf", "-inf", "1e400", "1e12", "", "abc",
                                  "1,5", "5e-324", "10 s"]),
                 st.text(max_size=6), st.floats().map(repr))


def _spm_options():
    from tests.pc_host.test_cli_numbers import OPTIONS
    return [o for o in OPTIONS if not o[0].startswith("python -m")]


@FUZZ
@given(option=st.sampled_from(_spm_options()), text=_BAD)
def test_a_bad_number_to_any_command_is_exit_2_with_one_line_never_a_run(option, text):
    """Through ``main`` as a user types it: a value its option refuses ends in argparse's
    exit 2 with the option named, before anything runs (spm dsp never execs its DSP)."""
    import argparse

    cmd, flag, number, _ = option
    try:
        number.parse(text)
    except argparse.ArgumentTypeError:
        pass
    else:
        return                                  # a good value: test_cli_numbers' business
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main([*cmd.split(), f"{flag}={text}", *_POSITIONAL.get(cmd, [])])
    assert code == 2
    lines = err.getvalue().strip().splitlines()
    assert lines[-1].startswith(f"spm {cmd}: error: argument {flag}: found ")
    assert "Traceback" not in err.getvalue()
