"""What every subcommand shares: --config/--set, CSV output, signals and error reporting."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from pc_host.cli._signals import Signals  # noqa: F401  (re-exported for the commands)
from pc_host.feasibility import MIN_SAMPLES_PER_PERIOD, CheckedSample, sample_as_checked
from pc_host.trajectory import (
    CsvTrajectory,
    Trajectory,
    load_trajectory,
)
from shared.config import Config, Spec, load_config
from shared.errors import ConfigError
from shared.geometry import outside_stroke
from shared.kinematics import Kinematics
from shared.names import leg_label, leg_names  # noqa: F401
from shared.options import DURATION_MAX_S, NumberOption

# The numbers of the trajectory commands, declared once (shared.options).
TRACK_DURATION = NumberOption("--duration", Spec(
    "s", "track only the first S seconds of the trajectory (at least one servo period, at "
    "most the span tracked)", gt=0, le=DURATION_MAX_S), "S")
# A grid finer than a microsecond resolves nothing a 1 ms servo follows.
RATE_MAX_HZ = 1e6
RATE = NumberOption("--rate-hz", Spec("Hz", "grid rate", gt=0, le=RATE_MAX_HZ), "HZ")


class _OneConfig(argparse.Action):
    """``--config FILE`` once: a second one is refused rather than silently dropping the
    first (one file is laid over the defaults; ``--set`` lays single keys over it)."""

    def __call__(self, parser, namespace, value, option_string=None):
        before = getattr(namespace, self.dest, None)
        if before is not None:
            parser.error(f"--config: found a second file {str(value)!r} after "
                         f"{str(before)!r}, expected one (the file is laid over the built-in "
                         "defaults; --set SECTION.KEY=VALUE lays single keys over it)")
        setattr(namespace, self.dest, value)


def config_parent() -> argparse.ArgumentParser:
    """Parent parser with the options that every command takes."""
    parent = argparse.ArgumentParser(add_help=False)
    group = parent.add_argument_group("configuration")
    group.add_argument("--config", metavar="FILE", type=Path, action=_OneConfig,
                       help="TOML machine description laid over the built-in defaults "
                            "(one file)")
    group.add_argument("--set", metavar="SECTION.KEY=VALUE", action="append", default=[],
                       dest="overrides",
                       help="override one key (TOML value), after --config; repeatable")
    return parent


def config_from_args(args: argparse.Namespace) -> Config:
    """The configuration the options ask for; raises ConfigError listing every problem."""
    return load_config(args.config, args.overrides)


RATE_HELP = (
    "grid rate (default and least: the servo rate 1/dsp.period_ns, 1000 Hz by default; "
    f"raised to {MIN_SAMPLES_PER_PERIOD} samples per period of the trajectory's fastest "
    "motion). The end of the trajectory, a ptp move's analytic peaks and 65 points across it, "
    "and every row of a CSV are sampled besides the grid: every command samples as spm check "
    "does")


def add_trajectory_arguments(parser: argparse.ArgumentParser, output: bool) -> None:
    """TRAJ, --rate-hz and (if ``output``) -o/--output, as every trajectory command takes them."""
    parser.add_argument("trajectory", metavar="TRAJ",
                        help="paper | paper-smooth | FILE.csv | ptp:x=20mm,T=2 ...")
    if output:
        parser.add_argument("-o", "--output", default="-",
                            help="output CSV (default: standard output; a device or FIFO is "
                                 "written as it is)")
    RATE.add_to(parser, help=RATE_HELP)


def sampled_legs(args: argparse.Namespace) -> tuple[Config, CheckedSample, np.ndarray,
                                                    np.ndarray, np.ndarray, list[str]]:
    """(config, samples, l, l_dot, l_ddot, the files read) of the command's TRAJ, sampled as
    ``spm check`` samples it (``pc_host.feasibility.sample_as_checked``: the grid at
    --rate-hz or more, and the feature times); the sampling notes go to stderr."""
    config = config_from_args(args)
    traj = load_trajectory(args.trajectory)
    checked = sample_as_checked(config, traj, args.rate_hz)
    for note in checked.notes:
        print(f"spm {args.command}: note: {note}", file=sys.stderr)
    s = checked.sample
    l, ld, ldd = Kinematics(config.geometry).leg_motion(s.pose, s.pose_rate, s.pose_acc)
    files = [traj.source] if isinstance(traj, CsvTrajectory) else []
    return config, checked, l, ld, ldd, files


def stroke_warning(command: str, config: Config, t_s: np.ndarray, l: np.ndarray) -> str | None:
    """One line on the samples (t_s (N,) s, leg lengths l (N, 6) m) outside the stroke:
    how many, the first one's time, leg and length, and the stroke; None if there are none."""
    lo, hi = config.geometry.leg_length_min_m, config.geometry.leg_length_max_m
    outside = outside_stroke(l, lo, hi)
    if not outside.any():
        return None
    k, leg = np.argwhere(outside)[0]
    return (f"spm {command}: warning: {int(outside.any(axis=1).sum())} sample(s) outside the "
            f"stroke, first at t = {t_s[k]:.4f} s, leg {leg_label(int(leg))}: {l[k, leg]:.6f} m, "
            f"stroke {lo:g}..{hi:g} m (see spm check)")


def add_run_arguments(parser: argparse.ArgumentParser, default_trajectory: str) -> None:
    """--trajectory, --duration and --step, as every command that runs a trajectory on the
    machine (spm pc, spm run, spm sim) takes them."""
    parser.add_argument("--trajectory", default=default_trajectory, metavar="TRAJ",
                        help="paper | paper-smooth | FILE.csv | ptp:x=20mm,T=2 ... "
                             f"(default {default_trajectory}; approached from the present "
                             "pose)")
    TRACK_DURATION.add_to(parser)
    parser.add_argument("--step", action="store_true",
                        help="no approach: feed the trajectory as printed from its time 0 "
                             "(paper: the 28 mm step at 0.2 s, a step test)")


def tracked_duration(args: argparse.Namespace, config: Config, traj: Trajectory
                     ) -> float | None:
    """``--duration`` of spm pc, run, sim, judged against the run: at least one servo period
    (less tracks nothing) and at most the span tracked (the window of ``paper``, the whole
    trajectory with ``--step``; more would be said to be tracked and is not). None: all of
    it. Raises ConfigError (exit 2) naming the option, the value and the bound."""
    from pc_host.host import tracking_window  # not for the commands that do not run

    if args.duration is None:
        return None
    period_s = config.dsp.period_ns * 1e-9
    t0, t1 = (0.0, traj.duration_s) if args.step else tracking_window(traj)
    span = t1 - t0
    if args.duration < period_s:
        expected = f"at least one servo period, {period_s:g} s (dsp.period_ns)"
    elif args.duration > span * (1 + 1e-12):
        expected = (f"at most the {span:g} s of {traj.name} that are tracked "
                    f"({'from its time 0, --step' if args.step else 'its window'}: "
                    f"{t0:g}..{t1:g} s; leave --duration out for all of it)")
    else:
        return args.duration
    raise ConfigError([TRACK_DURATION.problem(args.duration, expected)], "arguments")


def print_refusal(err, infeasible, command: str) -> int:
    """An infeasible trajectory's violations, one a line on ``err``, and that nothing moved;
    returns the exit code (1)."""
    from pc_host.cli._console import styled

    for f in infeasible.report.violations:
        err.print(styled("violation: ", "red") + f.describe())
    err.print(f"{command}: {infeasible.args[0].split(':')[0]}; nothing was moved")
    return 1

