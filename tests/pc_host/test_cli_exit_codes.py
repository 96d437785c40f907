"""The CLI's exit codes: 2 for a file that cannot be read or written, 0 for a warning that
is not a violation (1 is for violations; see test_cli.py and test_feasibility.py)."""

from __future__ import annotations

import pytest

from pc_host.cli import main


@pytest.fixture
def legs_csv(tmp_path):
    path = tmp_path / "legs.csv"
    path.write_text("t,l1,l2,l3,l4,l5,l6\n0,0.6,0.6,0.6,0.6,0.6,0.6\n")
    return path


@pytest.mark.parametrize("argv", [
    ["check", "{missing}.csv"],
    ["ik", "{missing}.csv"],
    ["dynamics", "{missing}.csv"],
    ["fk", "{missing}.csv"],
    ["check", "paper", "--config", "{missing}.toml"],
    ["config", "show", "--config", "{missing}.toml"],
])
def test_a_missing_input_file_exits_2_naming_it(tmp_path, capsys, argv):
    missing = tmp_path / "nope"
    argv = [a.format(missing=missing) for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert f"{missing}." in err and len(err.splitlines()) <= 2


@pytest.mark.parametrize("command", [["ik", "paper-smooth", "--rate-hz", "20"],
                                     ["dynamics", "paper-smooth", "--rate-hz", "20"],
                                     ["fk", "LEGS"]])
@pytest.mark.parametrize("where", ["no/such/dir/out.csv", "."])   # a missing folder, a folder
def test_an_unwritable_output_exits_2_naming_it(tmp_path, capsys, legs_csv, command, where):
    # (The suite may run as root, who writes wherever a mode bit forbids it: so the two
    # unwritable outputs are a path through a missing folder and a folder itself.)
    out = tmp_path / where
    argv = [str(legs_csv) if a == "LEGS" else a for a in command]
    assert main([*argv, "-o", str(out)]) == 2
    assert str(out) in capsys.readouterr().err


def test_ik_outside_the_stroke_warns_and_exits_0(tmp_path, capsys):
    out = tmp_path / "legs.csv"
    assert main(["ik", "paper-smooth", "--rate-hz", "100", "-o", str(out),
                 "--set", "geometry.leg_length_max_m=0.64"]) == 0
    err = capsys.readouterr().err
    assert "spm ik: warning:" in err and "outside the stroke" in err and "0.51..0.64 m" in err
    # the file is written whole, at the servo rate (100 Hz asked is raised to it)
    assert out.read_text().count("\n") == 13 * 1000 + 2


def test_dynamics_above_rated_rms_but_below_peak_warns_and_exits_0(tmp_path, capsys):
    """paper-smooth needs about 210 N RMS and at most 625 N on a leg: against a 200 N rated
    force that is a warning (heating), against the 720 N peak no violation."""
    out = tmp_path / "forces.csv"
    assert main(["dynamics", "paper-smooth", "--rate-hz", "100", "-o", str(out),
                 "--set", "actuator.force_rated_n=200"]) == 0
    err = capsys.readouterr().err
    assert ("spm dynamics: warning: RMS force above the rated 200 N on leg 1, leg 2, leg 3, "
            "leg 4, leg 5, leg 6") in err
    assert "peak force exceeded" not in err
