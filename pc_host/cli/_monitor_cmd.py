"""``spm monitor``: the live dashboard of an emulator's zenoh telemetry, from another terminal
(or another machine, through a zenohd router: docs/monitor.md)."""

from __future__ import annotations

import argparse
import time

from pc_host.cli._common import Signals, config_from_args
from pc_host.cli._console import stderr_console, stdout_console
from pc_host.dashboard import DashboardState, LiveDashboard
from shared.clock import now_ns, seconds_to_ns
from shared.config import Spec
from shared.errors import ConfigError, Problem, StartupError
from shared.options import DURATION_MAX_S, NumberOption

_POLL_S = 0.02              # the main loop's sleep between polls of the channels
_GET_TIMEOUT_S = 1.0        # the first liveliness get

DURATION = NumberOption("--duration", Spec(
    "s", "stop S seconds after connecting (default: until Ctrl-C)", gt=0,
    le=DURATION_MAX_S), "S")
# Faster than a terminal's eye (or than the 20 ms poll) redraws nothing new.
REFRESH = NumberOption("--refresh-hz", Spec("Hz", "redraws a second on a terminal", gt=0,
                                            le=50), "HZ")
LOG_EVERY = NumberOption("--log-s", Spec(
    "s", "seconds between log lines when stdout is not a terminal", gt=0,
    le=DURATION_MAX_S), "S")


def add_parser(subparsers, parents) -> None:
    p = subparsers.add_parser(
        "monitor", parents=parents, help="live view of a running emulator's telemetry (zenoh)",
        description="Connects to tcp/127.0.0.1:<telemetry.port> (loopback only, no scouting) "
                    "or to --connect's endpoint, subscribes the [dpram] instance's telemetry "
                    "and PC status and shows them live (a log line every few seconds when "
                    "stdout is not a terminal), and says when the emulator appears and "
                    "vanishes (its liveliness token). Runs until --duration or Ctrl-C "
                    "(exit 0).")
    p.add_argument("--connect", metavar="ENDPOINT", default=None,
                   help="be a client of the zenohd router at this endpoint instead, e.g. "
                        "tcp/192.168.1.20:7447 (docs/monitor.md)")
    DURATION.add_to(p)
    REFRESH.add_to(p, default=4.0)
    LOG_EVERY.add_to(p, default=5.0)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from pc_host.dashboard._monitor import Monitor  # zenoh loads only for this command

    config = config_from_args(args)
    instance, out = config.dpram.instance, stdout_console()
    stop = []
    with Signals(lambda: stop.append(1)):
        try:
            monitor = Monitor(instance, config.telemetry.port, router=args.connect)
        except ValueError as e:
            raise ConfigError([Problem("--connect", repr(args.connect),
                                       str(e).split(", expected ")[-1])], "arguments") from None
        except StartupError as e:
            stderr_console().print(f"spm monitor: {e}")
            return 2
        with monitor:
            state = DashboardState(config)
            t0 = now_ns()
            end = None if args.duration is None else t0 + seconds_to_ns(args.duration)
            with LiveDashboard(state, out, args.refresh_hz, args.log_s) as dash:
                def say(text: str) -> None:
                    dash.event(f"{(now_ns() - t0) / 1e9:7.2f} s  {text}")
                say(f"monitoring instance {instance!r} on {monitor.where}")
                present = monitor.present_now(_GET_TIMEOUT_S)
                state.set_presence(present)
                say("emulator present" if present else "no emulator yet")
                while not stop and (end is None or now_ns() < end):
                    for event in monitor.poll(state):
                        say(event)
                    dash.tick(now_ns())
                    time.sleep(_POLL_S)
                for event in monitor.poll(state):
                    say(event)
            c = monitor.counts
    out.print(f"spm monitor: {c.rows} telemetry rows in {c.batches} batches, {c.statuses} "
              f"statuses; emulator appeared {c.appeared}, vanished {c.vanished} times; "
              f"{state.missing_ticks} ticks missing", soft_wrap=True)
    if c.refused:
        stderr_console().print(f"spm monitor: {c.refused} messages refused, the last: "
                               f"{c.refused_why}")
    return 0
