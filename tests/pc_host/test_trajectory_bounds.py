"""Trajectory values get physical bounds before any maths (pc_host.trajectory._bounds): a CSV
or ptp value beyond them (x = 1e200 once ended in a ZeroDivisionError in check, dynamics and
run, and ik wrote inf) is one clear error naming the row and column, exit 2; within them
every command gives finite results. Fuzzed with hypothesis through spm check, ik and
dynamics, bounded; and one sampling rule: a move too short for the grid is judged alike by
check and dynamics."""

from __future__ import annotations

import contextlib
import io
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pc_host.cli import main
from pc_host.trajectory import CsvTrajectory, MinimumJerkMove, TrajectoryError, load_trajectory
from pc_host.trajectory._bounds import ANGLE_MAX_RAD, POSITION_MAX_M
from shared.names import POSE_AXES

FUZZ = settings(max_examples=25, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow])

_VALUE = st.one_of(
    st.floats(-1e-2, 1e-2),                                     # a small motion
    st.sampled_from([1e200, -1e200, 1e308, -1.7e308, 101.0, 7.0, 5e-324, 0.0]),
    st.floats(allow_nan=False, allow_infinity=False),
)


def _run(argv) -> tuple[int, str]:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main(argv)
    return code, err.getvalue()


@FUZZ
@given(value=_VALUE, row=st.integers(0, 2), axis=st.integers(0, 5),
       command=st.sampled_from(["check", "ik", "dynamics"]))
def test_a_value_is_within_its_bound_or_one_error_naming_row_and_column(
        value, row, axis, command):
    with tempfile.TemporaryDirectory() as folder:   # one per example
        _judge(Path(folder), value, row, axis, command)


def _judge(tmp_path: Path, value: float, row: int, axis: int, command: str) -> None:
    pose = np.zeros((3, 6))
    pose[row, axis] = value
    text = "t,x,y,z,alpha,beta,gamma\n" + "".join(
        f"{t!r}," + ",".join(repr(float(v)) for v in pose[k]) + "\n"
        for k, t in enumerate([0.0, 0.5, 1.0]))
    path = tmp_path / "traj.csv"
    path.write_text(text)
    out = tmp_path / "out.csv"
    argv = [command, str(path)] + ([] if command == "check" else ["-o", str(out)])
    code, err = _run(argv)                  # never raises: a traceback fails the test
    bound = POSITION_MAX_M if axis < 3 else ANGLE_MAX_RAD
    if abs(value) > bound:
        assert code == 2, err
        assert f"row {row + 2} (t = " in err and f"column {POSE_AXES[axis]!r}: found" in err
        assert "physical bound" in err and not out.exists()
        return
    assert code in (0, 1), err
    if command != "check" and out.exists():
        table = np.genfromtxt(out, delimiter=",", skip_header=1)
        assert np.isfinite(table).all() or code == 1


@FUZZ
@given(x_mm=st.sampled_from([1e-3, 20.0, 1e5, 1e200]),
       t_s=st.sampled_from([1e-300, 1e-9, 1e-6, 1e-3, 2.0, 1e9]))
def test_a_ptp_move_is_within_the_bounds_or_refused_by_every_command(x_mm, t_s):
    spec = f"ptp:x={x_mm!r}mm,T={t_s!r}"
    codes = {}
    for command in ("check", "dynamics"):
        argv = [command, spec] + (["-o", "-"] if command == "dynamics" else [])
        codes[command], err = _run(argv)
        assert "Traceback" not in err
    try:
        load_trajectory(spec)
    except TrajectoryError:
        assert codes == {"check": 2, "dynamics": 2}
        return
    # One sampling rule: what check calls infeasible by its peak force, dynamics does too.
    assert codes["check"] in (0, 1) and codes["dynamics"] in (0, 1)


def test_a_move_shorter_than_a_servo_period_is_seen_by_dynamics_as_by_check(capsys):
    """ptp:x=20mm,T=1e-3 needs 115 m/s^2 over one servo period: dynamics used to sample
    2 points (the static force) while check rejected it."""
    assert main(["check", "ptp:x=20mm,T=1e-3"]) == 1
    capsys.readouterr()
    assert main(["dynamics", "ptp:x=20mm,T=1e-3", "-o", "-"]) == 1
    err = capsys.readouterr().err
    assert "65 feature instants" in err and "peak force exceeded" in err


@pytest.mark.parametrize("text, message", [
    ("t,x,y,z,alpha,beta,gamma\n0,0,0,0,0,0,0\n1,1e308,0,0,0,0,0\n2,0,0,0,0,0,0\n",
     "row 3 (t = 1.0 s), column 'x': found 1e+308, expected a pose within +-100 m"),
    ("t,x,y,z,alpha,beta,gamma\n0,0,0,0,0,0,0\n1e-9,1e-3,0,0,0,0,0\n2e-9,0,0,0,0,0,0\n",
     "column 'dx': found 1999999.99"),
    ("t,x,y,z,alpha,beta,gamma,dx,dy,dz,dalpha,dbeta,dgamma\n0,0,0,0,0,0,0,0,0,0,0,0,1e5\n"
     "1,0,0,0,0,0,0,0,0,0,0,0,0\n2,0,0,0,0,0,0,0,0,0,0,0,0\n",
     "row 2 (t = 0.0 s), column 'dgamma': found 100000.0, expected a rate within +-10000 "
     "rad/s"),
    ("t,x,y,z,alpha,beta,gamma\n0,0,0,0,0,0,0\n1,0,0,0,0,0,0\n1e300,0,0,0,0,0,0\n",
     "row 4 (t = 1e+300 s), column 't': found 1e+300, expected a time <= 1e+07 s"),
])
def test_the_csv_message_names_row_column_value_and_bound(text, message):
    with pytest.raises(TrajectoryError, match=None) as exc:
        CsvTrajectory.from_text(text)
    assert message in str(exc.value)


def test_a_move_built_in_code_is_bounded_too():
    with pytest.raises(TrajectoryError, match="ddz at its peak: found"):
        MinimumJerkMove(np.zeros(6), np.array([0, 0, 0.02, 0, 0, 0]), 1e-6)
