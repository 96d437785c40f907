"""``spm dynamics``: columns, values, the summary and the exit code."""

from __future__ import annotations

import argparse

import numpy as np

from pc_host.cli import _dynamics_cmd
from pc_host.cli._common import config_parent
from pc_host.feasibility import sample_as_checked
from pc_host.trajectory import load_trajectory, sample_uniform
from shared.config import load_config
from shared.dynamics import DynamicsModel
from shared.kinematics import Kinematics


def spm(argv):
    """Run the command through its own parser (whether or not the lead has wired it yet)."""
    parser = argparse.ArgumentParser(prog="spm")
    _dynamics_cmd.add_parser(parser.add_subparsers(dest="command"), [config_parent()])
    args = parser.parse_args(argv)
    return args.run(args)


def read(path):
    return np.genfromtxt(path, delimiter=",", names=True)


def test_forces_csv_columns_and_values(tmp_path, capsys):
    out = tmp_path / "forces.csv"
    assert spm(["dynamics", "paper-smooth", "-o", str(out), "--rate-hz", "100"]) == 0
    table = read(out)
    names = table.dtype.names
    assert names[0] == "t" and len(names) == 25
    assert names[1:7] == tuple(f"l{i}" for i in range(1, 7))
    assert names[19:] == tuple(f"f{i}" for i in range(1, 7))
    # The instants spm check sees (one sampling rule for every command: at least the servo's)
    s = sample_as_checked(load_config(), load_trajectory("paper-smooth"), 100.0).sample
    machine = load_config().machine
    f = DynamicsModel(machine).forces(s.pose, s.pose_rate, s.pose_acc)
    l, _, ldd = Kinematics(machine.geometry).leg_motion(s.pose, s.pose_rate, s.pose_acc)
    got = np.column_stack([table[k] for k in names[19:]])
    assert np.array_equal(table["t"], s.t_s) and np.allclose(got, f, rtol=1e-15, atol=0)
    assert np.allclose(table["ldd3"], ldd[:, 2]) and np.allclose(table["l6"], l[:, 5])
    err = capsys.readouterr().err
    assert "peak |f|" in err and "RMS" in err and "(of 720)" in err and "(of 240)" in err


def test_csv_trajectory_with_derivative_columns(tmp_path):
    s = sample_uniform(load_trajectory("ptp:z=10mm,beta=2deg,T=0.5"), 200.0)
    cols = ["t", "x", "y", "z", "alpha", "beta", "gamma"]
    cols += ["d" + c for c in cols[1:7]] + ["dd" + c for c in cols[1:7]]
    traj = tmp_path / "traj.csv"
    data = np.column_stack([s.t_s, s.pose, s.pose_rate, s.pose_acc])
    np.savetxt(traj, data, delimiter=",", header=",".join(cols), comments="", fmt="%.17g")
    out = tmp_path / "f.csv"
    assert spm(["dynamics", str(traj), "-o", str(out), "--rate-hz", "200"]) == 0
    f = DynamicsModel(load_config().machine).forces(s.pose, s.pose_rate, s.pose_acc)
    table = read(out)       # sampled as spm check samples (the servo's rate): the CSV's rows too
    at_rows = np.isin(np.round(table["t"] * 200.0, 9), np.round(s.t_s * 200.0, 9))
    assert at_rows.sum() == s.t_s.size
    got = np.column_stack([table[f"f{i}"][at_rows] for i in range(1, 7)])
    assert np.allclose(got, f, rtol=1e-9, atol=1e-9)


def test_exit_1_when_the_peak_force_is_exceeded(tmp_path, capsys):
    out = tmp_path / "f.csv"
    argv = ["dynamics", "paper", "-o", str(out), "--rate-hz", "100"]
    assert spm(argv) == 0
    peak = np.max(np.abs(np.column_stack([read(out)[f"f{i}"] for i in range(1, 7)])))
    capsys.readouterr()
    assert spm(argv + ["--set", f"actuator.force_peak_n={peak * 0.99}",
                       "--set", f"actuator.force_rated_n={peak * 0.5}"]) == 1
    assert "peak force exceeded" in capsys.readouterr().err
    assert spm(argv + ["--set", f"actuator.force_peak_n={peak * 1.01}"]) == 0
