"""A loop process's real-time settings, where the machine permits them: the one definition of
the options (``spm dsp``, ``python -m dsp_node``, the benchmarks) and of how they are applied.

- SCHED_FIFO at a priority (the loop is not preempted by ordinary tasks);
- CPU affinity (the loop stays on one core, its caches with it);
- mlockall (no page fault on the 1 ms path);
- a CPU wake-up latency request, PM QoS (``/dev/cpu_dma_latency``, as cyclictest makes;
  not asked by default): while it is held, every idle CPU waits in a state it leaves within
  that many microseconds. At 0 idle CPUs poll: the loop wakes on time and finds its code and
  data in the caches. On a dedicated machine that is what a real-time host does; on a shared
  VM the host sees every vCPU busy and preempts them, and the multi-millisecond stalls
  multiply (docs/servo.md, "Real-time settings", has the figures). Released when the process
  closes it or ends (the kernel drops it with the file).

Each is asked only where the options ask for it; what the machine refuses is returned as one
line each (for one warning), never raised: a laptop without privileges still runs the loop,
only less punctually, and says so.
"""

from __future__ import annotations

import argparse
import ctypes
import os
import struct
from dataclasses import dataclass, field

PM_QOS_PATH = "/dev/cpu_dma_latency"
MAX_CPU_LATENCY_US = 2**31 - 1        # the request is a native int32
_MCL_CURRENT, _MCL_FUTURE = 1, 2


@dataclass(frozen=True)
class RealtimeOptions:
    """``priority``: SCHED_FIFO priority (0: the scheduler left alone); ``cpu``: the CPU to
    pin to (None: any); ``mlock``: lock all memory; ``cpu_latency_us``: the PM QoS wake-up
    latency to hold, us (-1: not asked)."""

    priority: int = 20
    cpu: int | None = None
    mlock: bool = True
    cpu_latency_us: int = -1

    def __post_init__(self) -> None:
        if not 0 <= self.priority <= 99:
            raise ValueError(f"real-time priority: found {self.priority}, expected 0 (not "
                             "asked) or a SCHED_FIFO priority 1..99")
        if self.cpu is not None and self.cpu < 0:
            raise ValueError(f"CPU: found {self.cpu}, expected a CPU number >= 0")
        if not -1 <= self.cpu_latency_us <= MAX_CPU_LATENCY_US:
            raise ValueError(f"CPU latency: found {self.cpu_latency_us} us, expected -1 (not "
                             f"asked) or a latency 0..{MAX_CPU_LATENCY_US} us")


def add_arguments(parser: argparse.ArgumentParser, priority: int = RealtimeOptions.priority,
                  whose: str = "") -> None:
    """The options on a command line: ``--rt-priority N``, ``--cpu N``, ``--no-mlock``,
    ``--cpu-latency-us N`` (defaults those of RealtimeOptions, ``priority`` for the first),
    in a group titled with ``whose`` they are (e.g. "of the DSP process")."""
    g = parser.add_argument_group(f"real-time settings{' ' + whose if whose else ''} "
                                  "(applied where permitted; one warning names what is "
                                  "refused)")
    default = RealtimeOptions(priority=priority)
    g.add_argument("--rt-priority", type=_bounded(0, 99, "0 (do not ask) or 1..99"),
                   default=default.priority, metavar="N",
                   help=f"SCHED_FIFO priority (default {priority}; 0: do not ask)")
    g.add_argument("--cpu", type=_bounded(0, None, "a CPU number >= 0"), default=default.cpu,
                   metavar="N", help="pin to CPU N")
    g.add_argument("--no-mlock", action="store_true", help="do not lock memory (mlockall)")
    g.add_argument("--cpu-latency-us", type=_bounded(-1, MAX_CPU_LATENCY_US,
                                                        "-1 (do not ask) or "
                                                        f"0..{MAX_CPU_LATENCY_US}"),
                   default=default.cpu_latency_us, metavar="N",
                   help=f"hold every CPU's wake-up latency at N us while running "
                        f"({PM_QOS_PATH}; 0: idle CPUs poll, wake-ups are punctual and warm; "
                        "for a dedicated machine: on a shared VM the host then preempts the "
                        "busy vCPUs, see docs/servo.md; default -1: do not ask)")


def _bounded(lo: int, hi: int | None, expected: str):
    """An argparse type: an int in lo..hi (hi None: no bound), else a message naming it."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = None
        if value is None or value < lo or (hi is not None and value > hi):
            raise argparse.ArgumentTypeError(f"found {text!r}, expected {expected}")
        return value
    return parse


def options_of(args: argparse.Namespace) -> RealtimeOptions:
    """The options parsed by :func:`add_arguments` (which has checked their ranges)."""
    return RealtimeOptions(args.rt_priority, args.cpu, not args.no_mlock, args.cpu_latency_us)


def argv_of(options: RealtimeOptions) -> list[str]:
    """The command-line form of ``options`` (``add_arguments`` parses it back to them)."""
    argv = ["--rt-priority", str(options.priority), "--cpu-latency-us",
            str(options.cpu_latency_us)]
    if options.cpu is not None:
        argv += ["--cpu", str(options.cpu)]
    if not options.mlock:
        argv.append("--no-mlock")
    return argv


@dataclass
class Applied:
    """What :func:`apply` did: ``refused`` (one line per setting the machine refused), and
    the PM QoS request it holds (``cpu_latency_us``, None when none is held) until
    ``release``."""

    refused: list[str] = field(default_factory=list)
    cpu_latency_us: int | None = None
    _fd: int | None = None

    def release(self) -> None:
        """Drop the PM QoS request (close its file). Idempotent; the rest stays as it is."""
        if self._fd is not None:
            fd, self._fd, self.cpu_latency_us = self._fd, None, None
            os.close(fd)

    def __enter__(self) -> Applied:
        return self

    def __exit__(self, *exc) -> None:
        self.release()


def apply(options: RealtimeOptions, pm_qos_path: str = PM_QOS_PATH) -> Applied:
    """Apply to this process what ``options`` ask and the machine permits; never raises on a
    refusal (see :class:`Applied`). Affinity first (the scheduler then places the FIFO task
    there), the latency request last."""
    done = Applied()
    refused = done.refused
    if options.cpu is not None:
        try:
            os.sched_setaffinity(0, {options.cpu})
        except (OSError, OverflowError) as exc:    # Overflow: beyond a C long, no such CPU
            refused.append(f"CPU affinity {options.cpu} ({getattr(exc, 'strerror', exc)})")
    if options.priority > 0:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(options.priority))
        except (OSError, AttributeError) as exc:
            refused.append(f"SCHED_FIFO {options.priority} ({getattr(exc, 'strerror', exc)})")
    if options.mlock:
        libc = ctypes.CDLL(None, use_errno=True)
        if libc.mlockall(_MCL_CURRENT | _MCL_FUTURE) != 0:
            refused.append(f"mlockall ({os.strerror(ctypes.get_errno())})")
    if options.cpu_latency_us >= 0:
        try:
            done._fd = _hold_latency(pm_qos_path, options.cpu_latency_us)
            done.cpu_latency_us = options.cpu_latency_us
        except OSError as exc:
            refused.append(f"CPU latency {options.cpu_latency_us} us ({pm_qos_path}: "
                           f"{exc.strerror or exc})")
    return done


def _hold_latency(path: str, latency_us: int) -> int:
    """Open the PM QoS file and write the request (a native int32, us); the request holds
    while the returned descriptor is open (not inherited by children: os.open's default)."""
    fd = os.open(path, os.O_WRONLY)
    try:
        if os.write(fd, struct.pack("i", latency_us)) != 4:
            raise OSError(f"short write to {path}")
    except BaseException:
        os.close(fd)
        raise
    return fd
