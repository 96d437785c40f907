"""``spm dynamics``: the actuator forces a trajectory needs, per the nominal model of eq. (6)."""

from __future__ import annotations

import argparse
import sys

import numpy as np

from pc_host.cli._common import add_trajectory_arguments, leg_names, sampled_legs, stroke_warning
from pc_host.csv_table import write_csv_file
from shared.dynamics import DynamicsModel, ForceAccumulator


def add_parser(subparsers, parents) -> None:
    """Register ``dynamics`` (TRAJ, -o/--output, --rate-hz) with the shared config options."""
    p = subparsers.add_parser(
        "dynamics", parents=parents,
        help="actuator forces of a trajectory (inverse dynamics) to a CSV",
        description="Inverse dynamics of a trajectory with the nominal model u = M l_dd + V + G "
                    "(eq. 6): t,l1..l6,ld1..ld6,ldd1..ldd6,f1..f6 (s, m, m/s, m/s^2, N). "
                    "Prints peak and RMS force per leg against the actuator's peak and rated "
                    "force and warns of samples outside the stroke; exit 1 if a leg needs "
                    "more than the peak force (spm check judges the whole trajectory). "
                    "Sampled at the instants spm check sees (see --rate-hz).")
    add_trajectory_arguments(p, output=True)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Write the forces CSV and the summary; 0 if within the peak force, 1 if not."""
    config, checked, l, ld, ldd, files = sampled_legs(args)
    sample = checked.sample
    forces = DynamicsModel(config.machine).forces(sample.pose, sample.pose_rate,
                                                  sample.pose_acc)
    header = ["t", *leg_names("l"), *leg_names("ld"), *leg_names("ldd"), *leg_names("f")]
    write_csv_file(args.output, header, [sample.t_s, *l.T, *ld.T, *ldd.T, *forces.T],
                   inputs=files)
    warning = stroke_warning("dynamics", config, sample.t_s, l)
    if warning:     # the forces are computed there all the same: a warning, not a failure
        print(warning, file=sys.stderr)
    bad = ~np.isfinite(forces).all(axis=1)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        print(f"spm dynamics: {int(bad.sum())} sample(s) at a singular pose, first at "
              f"t = {sample.t_s[k]:.4f} s: no forces there", file=sys.stderr)
        return 1
    totals = ForceAccumulator()     # the RMS over the grid, as spm check weighs it
    totals.add(sample.t_s[checked.uniform], forces[checked.uniform])
    totals.add(sample.t_s[~checked.uniform], forces[~checked.uniform], uniform=False)
    summary = totals.summary(config.actuator)
    grid = int(checked.uniform.sum())
    extra = f" and {len(sample) - grid} feature instants" if grid < len(sample) else ""
    print(f"spm dynamics: {grid} samples at {checked.rate_hz:g} Hz{extra}, "
          f"{sample.t_s[-1] - sample.t_s[0]:g} s", file=sys.stderr)
    for line in summary.lines():
        print(f"  {line}", file=sys.stderr)
    over = np.flatnonzero(summary.peak_exceeded)
    if over.size:
        legs = ", ".join(f"leg {j + 1} {summary.peak_n[j]:.1f} N" for j in over)
        print(f"spm dynamics: peak force exceeded: {legs}; the actuator's peak force is "
              f"{summary.force_peak_n:g} N", file=sys.stderr)
        return 1
    hot = np.flatnonzero(summary.rated_exceeded)
    if hot.size:
        legs = ", ".join(f"leg {j + 1}" for j in hot)
        print(f"spm dynamics: warning: RMS force above the rated {summary.force_rated_n:g} N "
              f"on {legs}", file=sys.stderr)
    return 0
