"""``spm pc``: the PC process against a running ``spm dsp`` (pc_host.host.PcHost)."""

from __future__ import annotations

import argparse

from pc_host.cli._common import Signals, add_run_arguments, config_from_args, print_refusal
from pc_host.cli._console import stderr_console, stdout_console
from pc_host.host import Infeasible, PcHost, Publisher
from pc_host.trajectory import load_trajectory
from shared.errors import StartupError


def add_parser(subparsers, parents) -> None:
    p = subparsers.add_parser(
        "pc", parents=parents, help="run a trajectory on a running DSP (spm dsp)",
        description="Attaches to the DSP of the same [dpram] instance, checks the trajectory "
                    "as spm check does (nothing moves if it fails: exit 1), moves from the "
                    "platform's present pose to the trajectory's start by a minimum-jerk "
                    "approach, settles, tracks it, brings the platform to rest and detaches "
                    "(the DSP stays up). Exit 0 at the end, 1 if the DSP held or faulted "
                    "(named), 2 if no DSP runs or the input is bad. SIGINT/SIGTERM stop at "
                    "rest.")
    add_run_arguments(p, "paper-smooth")
    p.add_argument("--no-telemetry", action="store_true", help="do not open zenoh")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    out, err = stdout_console(), stderr_console()
    config = config_from_args(args)
    traj = load_trajectory(args.trajectory)
    host = PcHost(config, traj, step=args.step, duration_s=args.duration,
                  open_publisher=Publisher.opener(config, not args.no_telemetry),
                  log=lambda m: out.print(m))
    try:
        with Signals(host.request_stop):
            report = host.run()
    except Infeasible as e:
        return print_refusal(err, e, "spm pc")
    except StartupError as e:
        err.print(f"spm pc: {e}")
        return 2
    _render(out, err, report)
    return report.exit_code


def _render(out, err, r) -> None:
    phases = ", ".join(f"{k} ticks {a}..{b} (max |e| {r.max_error_m.get(k, 0.0) * 1e3:.3f} mm)"
                       for k, (a, b) in r.phases.items())
    out.print(f"phases: {phases}")
    c, a = r.cycle_ns, r.model_age_ticks
    out.print(f"model cycle: {c.get('count', 0)} models, median {c.get('p50', 0) / 1e3:.1f} us, "
              f"p99 {c.get('p99', 0) / 1e3:.1f} us; model age at the DSP: median "
              f"{a.get('p50', 0)}, p99 {a.get('p99', 0)} ticks; CPU {100 * r.cpu_share:.1f} %; "
              f"telemetry {r.telemetry_read} read, {r.telemetry_lost} lost")
    out.print(f"PC loop: {r.stall_count} stalls > 20 ms, longest gap "
              f"{r.longest_gap_s * 1e3:.0f} ms; {r.feeding_priority}")
    line = f"{r.outcome} (DSP {r.state}" + (f", faults {', '.join(r.faults)})" if r.faults
                                             else ")")
    (out if r.exit_code == 0 else err).print(("spm pc: " if r.exit_code else "") + line)
