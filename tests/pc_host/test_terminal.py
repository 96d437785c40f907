"""The terminal: user text is never rich markup, a closed pipe is not an error, --version,
and the key listing reads at 80 columns."""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys

import pytest

from pc_host.cli import main
from pc_host.cli._console import CliConsole

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def _spm(*args: str, stdout=subprocess.PIPE) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=REPO, COLUMNS="80")
    return subprocess.run([sys.executable, "-m", "pc_host.cli", *args], cwd=REPO, env=env,
                          stdout=stdout, stderr=subprocess.PIPE, text=True, timeout=120)


@pytest.mark.parametrize("text", ["[/]", "a[red]b[/red]", "x [s] y", "[bold", "\\[x]"])
def test_user_text_is_shown_as_it_is(text, capsys):
    assert main(["config", "describe", "hal.address", "--set", f"hal.address={json.dumps(text)}"]) == 0
    out = capsys.readouterr().out
    assert f"hal.address = {text}" in out


def test_a_console_turns_a_broken_pipe_into_brokenpipeerror_not_exit_1():
    class Closed(io.StringIO):
        def write(self, s):
            raise BrokenPipeError

    with pytest.raises(BrokenPipeError):
        CliConsole(file=Closed()).print("hello")


@pytest.mark.parametrize("args", [("config", "describe"), ("check", "paper-smooth"),
                                  ("ik", "paper-smooth")])
def test_a_closed_pipe_exits_0_without_a_traceback(args):
    read_end, write_end = os.pipe()
    os.close(read_end)                       # the reader is gone before the first write
    try:
        done = _spm(*args, stdout=write_end)
    finally:
        os.close(write_end)
    assert done.returncode == 0, done.stderr
    assert "Traceback" not in done.stderr


def test_version(capsys):
    assert main(["--version"]) == 0      # argparse's SystemExit is main's return code
    assert capsys.readouterr().out.startswith("spm ")


def test_the_key_listing_fits_80_columns():
    done = _spm("config", "describe")
    assert done.returncode == 0
    lines = done.stdout.splitlines()
    assert len(lines) > 50 and max(len(line.rstrip()) for line in lines) <= 80
    assert any(line.startswith("actuator.force_peak_n = 720.0 N") for line in lines)
