"""``spm ik`` and ``spm fk``: kinematics of whole trajectories, file to file."""

from __future__ import annotations

import argparse
import sys

import numpy as np

from pc_host.cli._common import (
    add_trajectory_arguments,
    config_from_args,
    leg_names,
    sampled_legs,
    stroke_warning,
)
from pc_host.csv_table import CsvSchema, check_output_path, read_csv_file, write_csv_file
from shared.geometry import outside_stroke
from shared.kinematics import FkStatus, ForwardKinematics
from shared.names import POSE_AXES, leg_label

LEG_SCHEMA = CsvSchema(required=("t", *leg_names("l")),
                       groups=(tuple(leg_names("ld")), tuple(leg_names("ldd"))))


def add_parser(subparsers, parents) -> None:
    ik = subparsers.add_parser(
        "ik", parents=parents, help="inverse kinematics of a trajectory to a legs CSV",
        description="Leg lengths, rates and accelerations of a trajectory: "
                    "t,l1..l6,ld1..ld6,ldd1..ldd6 (s, m, m/s, m/s^2), at the instants spm "
                    "check sees (see --rate-hz).")
    add_trajectory_arguments(ik, output=True)
    ik.set_defaults(run=run_ik)

    fk = subparsers.add_parser(
        "fk", parents=parents, help="forward kinematics of a legs CSV to a poses CSV",
        description="Newton-Raphson forward kinematics, warm-started along the file: "
                    "t,x,y,z,alpha,beta,gamma,iterations,residual_m,status. "
                    "Exit 1 if any row does not converge.")
    fk.add_argument("legs", metavar="LEGS_CSV",
                    help="CSV with columns t,l1..l6 (ld*, ldd* allowed and ignored)")
    fk.add_argument("-o", "--output", default="-", help="output CSV (default: standard output)")
    fk.set_defaults(run=run_fk)


def run_ik(args: argparse.Namespace) -> int:
    config, checked, l, ld, ldd, files = sampled_legs(args)
    t = checked.sample.t_s
    header = ["t", *leg_names("l"), *leg_names("ld"), *leg_names("ldd")]
    write_csv_file(args.output, header, [t, *l.T, *ld.T, *ldd.T], inputs=files)
    warning = stroke_warning("ik", config, t, l)
    if warning:
        print(warning, file=sys.stderr)
    return 0


def run_fk(args: argparse.Namespace) -> int:
    config = config_from_args(args)
    check_output_path(args.output, [args.legs])
    table = read_csv_file(args.legs, LEG_SCHEMA)
    table.check_increasing("t")
    lengths = table.stack(leg_names("l"))
    solver = ForwardKinematics(config.geometry, config.kinematics)
    n = len(table.lines)
    poses = np.empty((n, 6))
    iterations = np.empty(n, dtype=np.int64)
    residual = np.empty(n)
    codes = np.empty(n, dtype=np.int8)
    diag = solver.diagnostics       # [iterations, residual_m, condition] of the last solve
    for i in range(n):
        codes[i] = solver.solve_into(lengths[i])
        poses[i] = solver.pose
        iterations[i], residual[i] = diag[0], diag[1]
    converged = codes == FkStatus.CONVERGED
    poses[~converged] = np.nan        # a failed row has no pose: never the last iterate's
    names = np.array([s.name.lower() for s in FkStatus], dtype=object)
    write_csv_file(args.output, ["t", *POSE_AXES, "iterations", "residual_m", "status"],
                   [table.columns["t"], *poses.T, iterations, residual, names[codes]],
                   ["%.17g"] * 7 + ["%d", "%.3e", "%s"], inputs=[args.legs])
    failed = np.flatnonzero(~converged)
    worst = f"{residual[converged].max():.2e} m" if converged.any() else "none"
    print(f"spm fk: {n} rows; iterations median {np.median(iterations):g}, "
          f"p99 {np.percentile(iterations, 99):g}, max {iterations.max()}; "
          f"largest converged residual {worst}", file=sys.stderr)
    if failed.size:
        i = int(failed[0])
        print(f"spm fk: {failed.size} row(s) did not converge (pose NaN); first: row "
              f"{table.lines[i]} (t = {table.columns['t'][i]:g} s): {names[codes[i]]}"
              f"{_why(config, lengths[i], residual[i])}", file=sys.stderr)
        return 1
    return 0


def _why(config, lengths_m: np.ndarray, residual_m: float) -> str:
    """What made a row fail, for the message: lengths off the stroke, else the residual."""
    g = config.geometry
    lo, hi = g.leg_length_min_m, g.leg_length_max_m
    outside = np.flatnonzero(outside_stroke(lengths_m, lo, hi))
    if outside.size:
        legs = ", ".join(f"leg {leg_label(j)} {lengths_m[j]:.6g} m" for j in outside)
        return f": {legs} outside the stroke {lo:g}..{hi:g} m"
    return f", residual {residual_m:.3e} m"
