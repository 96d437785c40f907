"""Messages that used to mislead (issue 19, part 6): each says what is wrong in the user's
own terms, with the exit code the README gives."""

from __future__ import annotations

import subprocess
import sys

import pytest

from pc_host.cli import main
from shared.config import load_config
from shared.errors import ConfigError


def test_an_option_before_the_command_is_said_to_go_after_it(capsys):
    assert main(["--config", "x.toml", "check", "paper"]) == 2
    err = capsys.readouterr().err
    assert ("spm: --config: found before the command 'check', expected after it (every "
            "option belongs to a command): spm check --config x.toml paper") in err
    assert "invalid choice" not in err


def test_a_second_config_file_is_refused_not_dropped(tmp_path, capsys):
    a, b = tmp_path / "a.toml", tmp_path / "b.toml"
    a.write_text("[platform]\nmass_kg = 50.0\n")
    b.write_text("")
    # spm's main returns argparse's exit code (it stops SystemExit: the signal mechanism)
    assert main(["config", "show", "--config", str(a), "--config", str(b)]) == 2
    assert f"--config: found a second file '{b}' after '{a}', expected one" in \
        capsys.readouterr().err


def test_describe_with_a_prefix_no_key_has_says_so(capsys):
    assert main(["config", "describe", "nosuchprefix"]) == 2
    err = capsys.readouterr().err
    assert "PREFIX: found 'nosuchprefix', expected the start of a key: no key starts with it" \
        in err and "actuator, control" in err
    assert main(["config", "describe", "actuator.force"]) == 0


def test_a_derived_plant_key_is_named_by_the_key_the_user_wrote():
    with pytest.raises(ConfigError) as exc:
        load_config(None, ["platform.mass_kg=1e-300"])
    (problem,) = exc.value.problems
    assert problem.key == "platform.mass_kg"
    assert "which [plant.departures] makes 0.0 on the simulated plant " \
           "(plant.platform.mass_kg)" in problem.found
    with pytest.raises(ConfigError) as exc:         # a plant key written stays its own
        load_config(None, ["plant.platform.mass_kg=0"])
    assert [p.key for p in exc.value.problems] == ["plant.platform.mass_kg"]


def test_a_trailing_comma_in_a_csv_header_is_named_as_such(tmp_path, capsys):
    path = tmp_path / "t.csv"
    path.write_text("t,x,y,z,alpha,beta,gamma,\n0,0,0,0,0,0,0,\n1,0,0,0,0,0,0,\n"
                    "2,0,0,0,0,0,0,\n")
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err
    assert "row 1: found no name for column(s) [8] of 8 (a trailing comma?)" in err
    assert "['']" not in err


@pytest.mark.parametrize("argv, code, message", [
    ([":"], 2, "board ':': found no backend of that name and no 'package.module:Class' form"),
    (["sim:"], 2, "board 'sim:': found no backend of that name"),
    (["no_such_pkg.mod:Port"], 2, "board 'no_such_pkg.mod:Port': found no module "
                                  "'no_such_pkg.mod'"),
    (["--help"], 0, "run the board conformance suite"),
])
def test_the_conformance_tool_names_a_malformed_board_and_help_is_exit_0(argv, code, message):
    done = subprocess.run([sys.executable, "-m", "hal.conformance", *argv],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == code, done.stderr
    assert message in (done.stdout if code == 0 else done.stderr)
    assert "Traceback" not in done.stderr
