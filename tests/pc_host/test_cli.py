"""The spm command line: kinematics tools end to end, exit codes and messages."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from pc_host.cli import main
from pc_host.trajectory import PaperSmoothTrajectory, sample_uniform


def read(path):
    return np.genfromtxt(path, delimiter=",", names=True, dtype=None, encoding=None)


def test_ik_then_fk_round_trip(tmp_path, capsys):
    legs, poses = tmp_path / "legs.csv", tmp_path / "poses.csv"
    # 200 Hz asked, the servo's 1000 Hz given (every command samples as spm check does).
    assert main(["ik", "paper-smooth", "-o", str(legs), "--rate-hz", "200"]) == 0
    assert "sampled at 1000 Hz, not at the 200 Hz asked" in capsys.readouterr().err
    table = read(legs)
    assert table.dtype.names[:7] == ("t", "l1", "l2", "l3", "l4", "l5", "l6")
    assert len(table.dtype.names) == 19 and table.size == 13 * 1000 + 1
    assert main(["fk", str(legs), "-o", str(poses)]) == 0
    out = read(poses)
    assert out.dtype.names == ("t", "x", "y", "z", "alpha", "beta", "gamma", "iterations",
                               "residual_m", "status")
    assert set(out["status"]) == {"converged"}
    expected = sample_uniform(PaperSmoothTrajectory(), 1000.0).pose
    got = np.column_stack([out[k] for k in ("x", "y", "z", "alpha", "beta", "gamma")])
    assert np.allclose(got, expected, atol=1e-9)
    assert "iterations median" in capsys.readouterr().err


def test_fk_reports_rows_that_fail(tmp_path, capsys):
    legs = tmp_path / "legs.csv"
    legs.write_text("t,l1,l2,l3,l4,l5,l6\n0,0.6,0.6,0.6,0.6,0.6,0.6\n"
                    "0.001,0.6,0.6,0.6,0.6,0.6,0.95\n")
    assert main(["fk", str(legs), "-o", str(tmp_path / "p.csv")]) == 1
    err = capsys.readouterr().err
    assert ("1 row(s) did not converge (pose NaN); first: row 3 (t = 0.001 s): invalid_input: "
            "leg 6 0.95 m outside the stroke 0.51..0.71 m") in err
    rows = (tmp_path / "p.csv").read_text().splitlines()
    assert rows[2].split(",")[1:7] == ["nan"] * 6 and rows[2].endswith(",invalid_input")
    assert "nan" not in rows[1]


@pytest.mark.parametrize("text, message", [
    ("t,l1,l2,l3,l4,l5\n0,1,1,1,1,1\n", "missing column(s) ['l6']"),
    ("t,l1,l2,l3,l4,l5,l6\n0,0.6,0.6,x,0.6,0.6,0.6\n", "row 2, column 'l3': found 'x', "
     "expected a number"),
    ("t,l1,l2,l3,l4,l5,l6\n0.1,0.6,0.6,0.6,0.6,0.6,0.6\n0.1,0.6,0.6,0.6,0.6,0.6,0.6\n",
     "row 3, column 't': found 0.1, expected a time after 0.1 s of row 2"),
    ("t,l1,l2,l3,l4,l5,l6,ld1\n0,0.6,0.6,0.6,0.6,0.6,0.6,0\n", "found column(s) ['ld1'] "
     "without"),
])
def test_fk_bad_csv_exits_2_with_the_problem(tmp_path, capsys, text, message):
    legs = tmp_path / "legs.csv"
    legs.write_text(text)
    assert main(["fk", str(legs)]) == 2
    assert message in capsys.readouterr().err


def test_check_paper_is_feasible_and_notes_its_steps(capsys):
    assert main(["check", "paper"]) == 0
    out = capsys.readouterr().out
    assert "feasible" in out
    assert "position step between t = 0.1990 and 0.2000 s" in out
    assert "position step between t = 12.0000 and 12.0010 s" in out


def test_check_names_time_leg_value_and_limit_of_a_violation(capsys):
    assert main(["check", "paper", "--set", "geometry.leg_length_max_m=0.64"]) == 1
    captured = capsys.readouterr()
    # Violations go to stderr, one line each (never wrapped), as the README says.
    assert ("violation: longest leg of leg 5 is 0.645839 m at t = 7.6270 s, limit 0.64 m\n"
            in captured.err)
    assert "violation" not in captured.out


def test_check_speed_limit(capsys):
    assert main(["check", "paper-smooth", "--set", "actuator.speed_max_mps=0.1"]) == 1
    assert "violation: peak leg speed" in capsys.readouterr().err


def test_bad_config_exits_2_with_one_line_per_problem(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[platform]\nmass_kg = -1\ncolour = 'red'\n")
    assert main(["config", "show", "--config", str(bad)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert err[0].endswith("bad.toml: 2 problem(s)")
    assert any("platform.mass_kg: found -1, expected a number > 0 and <= 1e+06 [kg]" in e
               for e in err)
    assert any("platform.colour: found an unknown key" in e for e in err)


def test_bad_trajectory_spec_exits_2(capsys):
    assert main(["check", "papper"]) == 2
    assert "paper" in capsys.readouterr().err


def test_config_show_prints_loadable_toml(tmp_path, capsys):
    assert main(["config", "show", "--set", "platform.mass_kg=92"]) == 0
    shown = tmp_path / "shown.toml"
    shown.write_text(capsys.readouterr().out)
    assert main(["config", "show", "--config", str(shown)]) == 0
    assert "mass_kg = 92.0" in capsys.readouterr().out


def test_module_entry_point_runs():
    done = subprocess.run([sys.executable, "-m", "pc_host.cli", "--help"], capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 0 and "check" in done.stdout


def test_config_describe_lists_keys_with_units_and_ranges(capsys):
    assert main(["config", "describe", "platform", "--set", "platform.mass_kg=93"]) == 0
    out = capsys.readouterr().out
    row = next(line for line in out.splitlines() if "platform.mass_kg" in line)
    assert "93.0" in row and "kg" in row and "> 0" in row
    assert "actuator." not in out


def test_check_rejects_csv_rows_too_close_for_finite_differences(tmp_path, capsys):
    path = tmp_path / "tiny.csv"
    path.write_text("t,x,y,z,alpha,beta,gamma\n0,0,0,0,0,0,0\n1e-320,0.01,0,0,0,0,0\n"
                    "1,0,0,0,0,0,0\n")
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err                   # one cause, one line
    assert "row 2 (t = 0.0 s), column 'dx': found nan" in err and "rows too close in time" \
        in err and "(and 11 more columns of this row: 'dy', " in err


def test_spreadsheet_csv_with_byte_order_mark(tmp_path, capsys):
    path = tmp_path / "excel.csv"
    path.write_bytes(b"\xef\xbb\xbft,x,y,z,alpha,beta,gamma\r\n0,0,0,0,0,0,0\r\n"
                     b"0.5,0.01,0,0,0,0,0\r\n1,0,0,0,0,0,0\r\n")
    assert main(["check", str(path)]) == 0
    legs = tmp_path / "legs.csv"
    legs.write_bytes(b"\xff\xfet\x00")  # UTF-16: not text we read
    assert main(["fk", str(legs)]) == 2
    assert "not UTF-8" in capsys.readouterr().err


def test_absurd_sample_count_is_bad_input(capsys):
    assert main(["ik", "paper", "--rate-hz", "1e6"]) == 2      # 1.3e7 samples
    assert "expected at most 1e+07 samples" in capsys.readouterr().err


def test_closed_output_pipe_is_not_an_error():
    proc = subprocess.Popen([sys.executable, "-m", "pc_host.cli", "ik", "paper"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.readline()
    proc.stdout.close()
    try:
        err = proc.stderr.read().decode()
        assert proc.wait(timeout=60) == 0, err
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert "Broken pipe" not in err
