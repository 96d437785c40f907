"""``spm pc``: the PC process against a running ``spm dsp`` (pc_host.host.PcHost)."""

from __future__ import annotations

import argparse

from pc_host.cli._common import (
    Signals,
    add_run_arguments,
    config_from_args,
    print_refusal,
    tracked_duration,
)
from pc_host.cli._console import stderr_console, stdout_console
from pc_host.host import Infeasible, PcHost, Publisher
from pc_host.run._summary import fault_line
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
    host = PcHost(config, traj, step=args.step,
                  duration_s=tracked_duration(args, config, traj),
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


def phase_lines(r) -> str:
    """Each planned phase's ticks and how far it ran: its max |e| once complete; "stopped at
    tick N" and the max so far for the phase the run ended in (a figure of part of a phase
    is not its result); "not reached" for those after; "no telemetry read" where the PC read
    none (its max |e| would be a 0 it never measured)."""
    parts = []
    for name, (a, b) in r.phases.items():
        known = r.telemetry_read > 0 and name in r.max_error_m
        e = f"{r.max_error_m[name] * 1e3:.3f} mm" if known else "unknown: no telemetry read"
        if r.outcome == "done" or r.last_tick >= b:     # done: the end's ticks need no wait
            parts.append(f"{name} ticks {a}..{b} (max |e| {e})")
        elif r.last_tick >= a:
            parts.append(f"{name} ticks {a}..{b} (stopped at tick {r.last_tick}: max |e| so "
                         f"far {e}, not a result)")
        else:
            parts.append(f"{name} ticks {a}..{b} (not reached)")
    return ", ".join(parts)


def figure_lines(r) -> list[str]:
    """The PC's figures, each one measured or said to be unknown and why (a DSP that faulted
    before the run, or stopped beating, leaves some unmeasured: never a 0 as a result)."""
    c, a = r.cycle_ns, r.model_age_ticks
    looped = r.last_tick >= 0              # the run reached its loop: CPU and telemetry
    cycle = (f"model cycle: {c['count']} models, median {c['p50'] / 1e3:.1f} us, p99 "
             f"{c['p99'] / 1e3:.1f} us" if c.get("count") else
             "model cycle: unknown (no model computed)")
    age = (f"model age at the DSP: median {a['p50']}, p99 {a['p99']} ticks" if a.get("count")
           else "model age at the DSP: unknown (no telemetry row of a running model read)")
    cpu = f"CPU {100 * r.cpu_share:.1f} %" if looped else "CPU unknown (the run never looped)"
    tel = (f"telemetry {r.telemetry_read} read, {r.telemetry_lost} lost since the attach"
           if looped else "telemetry: none read")
    return [f"{cycle}; {age}", f"{cpu}; {tel}"]


def _render(out, err, r) -> None:
    out.print(f"phases: {phase_lines(r)}")
    for line in figure_lines(r):
        out.print(line)
    out.print(f"PC loop: {r.stall_count} stalls > 20 ms, longest gap "
              f"{r.longest_gap_s * 1e3:.0f} ms; {r.feeding_priority}")
    if r.outcome.startswith("the DSP stopped (no heartbeat)"):
        out.print(f"the DSP stopped beating after tick {r.last_tick}: the figures above are "
                  f"up to the last telemetry it wrote; what it did after is unknown")
    (out if r.exit_code == 0 else err).print(("spm pc: " if r.exit_code else "")
                                             + f"{r.outcome} (DSP {r.state})")
    out.print(fault_line(r.faults))
