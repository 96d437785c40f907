"""The lock-step harness: the PC's run and the DSP's ticks in one process on a virtual clock.

The very code of real time, driven by one clock that moves only when the DSP ticks:

- the DSP: ``dsp_node.ServoLoop`` (its ``serve(1)``: pacing, board I/O, ServoCore, the
  dual-port RAM) on ``hal.create_board(config, timing="lockstep")``, where each write moves
  the simulated plant by exactly one period;
- the PC: ``pc_host.host.PcHost`` unchanged (check, attach, present pose, RunPlan, ARM,
  Feeder, ModelCycle on PcCycle, RUN, drain, STOP, IDLE), given the virtual clock and, in
  place of the doorbell's wait, the harness's ``wait``: serve the DSP's next tick, then take
  its ring from the real doorbell.

Both sides meet in a real dual-port RAM (a private segment ``spm-lockstep-<pid>-<n>``,
created as the DSP side and removed at the end; one that a killed harness left is reaped by
the next run, ``reap_lockstep``, as a launcher reaps a killed DSP's), so the setpoint FIFO's
pop rule, the mailboxes' seqlocks, the telemetry ring and the command word work exactly as
between two processes; it costs a few microseconds a tick. The PC's work takes no virtual
time: it wakes on every tick, and its model reaches the DSP ``[lockstep] model_delay_ticks``
after the feedback it was computed from (ModelCycle's hold-back, on the virtual clock,
replaces ``host.model_delay_s``). Deterministic: the telemetry of two runs is equal bit for
bit (the dynamics records too, but for ``compute_ns``, the wall time the PC's step took).

In lock-step the DSP asks whether its PC is alive when a command arrives (``serve(1)``'s own
liveness check is every ``liveness_ticks`` of one call); a PC that stops beating is not a
lock-step case.
"""

from __future__ import annotations

import dataclasses
import itertools
import os
import re
import time

from dsp_node import ServoLoop
from hal import create_board
from pc_host.host import PcHost, RunReport, require_feasible
from shared.clock import VirtualClock, now_ns, seconds_to_ns, seconds_to_ticks
from shared.config import lockstep_problems
from shared.dpram import PREFIX, SHM_DIR, Dpram, Side, pid_alive, reap
from shared.errors import ConfigError

# The DSP serves this many ticks in IDLE before the PC attaches, as a DSP that has been up
# for a while (longer than the default supervisor.model_max_age_s of 100 ticks).
IDLE_TICKS = 200
# Progress is reported every this many ticks (a bar at 1 kHz: a few updates a virtual second).
PROGRESS_TICKS = 250

LockstepResult = RunReport
"""What a lock-step run did: PcHost's RunReport, with ``ticks`` every DSP tick served (from
IDLE_TICKS before the PC attached) and
``wall_s`` the wall time of the whole call (check, set-up, run)."""

_runs = itertools.count(1)
_LOCKSTEP = re.compile(rf"{PREFIX}(lockstep-(\d+)-\d+)")


def reap_lockstep(timeout_ns: int, shm_dir: str = SHM_DIR) -> list[str]:
    """Remove the lock-step segments of harnesses that are gone (the PID in the name has
    ended: a killed ``spm sim``); returns what was removed. A live harness's are left alone
    (their heartbeats run on virtual time: only the PID tells)."""
    removed = []
    try:
        names = os.listdir(shm_dir)
    except OSError:
        return removed
    for name in names:
        m = _LOCKSTEP.fullmatch(name)
        if m is None or int(m.group(2)) == os.getpid() or pid_alive(int(m.group(2))):
            continue
        try:
            what = reap(m.group(1), timeout_ns, shm_dir)
        except Exception:           # not ours to judge (unreadable): left for a person
            what = None
        if what:
            removed.append(what)
    return removed


def lockstep_config(config):
    """``config`` for one lock-step run: its own segment name, and the PC's hold-back set
    from ``[lockstep] model_delay_ticks`` (a model of tick k is written after tick
    k + delay - 1, so that the DSP first uses it at tick k + delay)."""
    delay_ticks = config.lockstep.model_delay_ticks
    host = dataclasses.replace(config.host, model_delay_s=(delay_ticks - 1)
                               * config.dsp.period_ns * 1e-9)
    dpram = dataclasses.replace(config.dpram, instance=f"lockstep-{os.getpid()}-{next(_runs)}")
    return dataclasses.replace(config, host=host, dpram=dpram)


class _Pump:
    """The PC's wait: one DSP tick per call, then the doorbell looked at (not waited on)."""

    def __init__(self, stop_ticks: int, progress):
        self.loop: ServoLoop | None = None       # set once the DSP side exists
        self.host: PcHost | None = None
        self.stop_ticks = stop_ticks
        self.progress = progress
        self.ticks = 0

    def wait(self, timeout_ns: int) -> bool:
        self.loop.serve(1)
        self.ticks += 1
        if self.progress is not None and self.ticks % PROGRESS_TICKS == 0:
            self.progress(self.ticks, max(self.ticks, self.total()))
        return self.host.dpram.bell.wait(0)

    def total(self) -> int:
        """The ticks the run will take: to the plan's last tick, plus the stop to rest."""
        phases = self.host.report.phases
        if not phases:
            return self.ticks + 1
        return max(b for _, b in phases.values()) + self.stop_ticks


def check_lockstep(config, trajectory) -> None:
    """Raise what ``run_lockstep`` refuses before anything exists: ConfigError when
    ``lockstep_problems`` finds one, ``pc_host.host.Infeasible`` for a trajectory that fails
    ``spm check``."""
    problems = lockstep_problems(config)
    if problems:
        raise ConfigError(problems, "lock-step")
    require_feasible(config, trajectory, f"trajectory {trajectory.name}")


def run_lockstep(config, trajectory, *, step: bool = False, duration_s: float | None = None,
                 sink=None, progress=None, checked: bool = False) -> LockstepResult:
    """Run ``trajectory`` (pc_host.trajectory) on the simulated board in lock-step: home,
    IDLE_TICKS in IDLE, ARM, the approach from the homing pose, the trajectory, the stop to
    rest, IDLE.

    ``step`` and ``duration_s`` as ``spm pc``'s; ``sink``: the run-log sink (every TELEMETRY
    row from the DSP's first tick, every model the PC wrote); ``progress(done_ticks,
    total_ticks)`` every PROGRESS_TICKS ticks and once at the end. Raises what
    ``check_lockstep`` raises (nothing was created), unless ``checked``: the caller ran it
    already (``spm sim``, before its run folder exists), so it is not run twice;
    StartupError for a board that cannot run in lock-step. ``exit_code`` 0: ran to the end.
    """
    wall0 = time.perf_counter()
    if not checked:     # before the segment exists: the attach then finds a fresh DSP
        check_lockstep(config, trajectory)
    config = lockstep_config(config)
    reap_lockstep(seconds_to_ns(config.dpram.heartbeat_timeout_s))
    clock = VirtualClock()
    pump = _Pump(seconds_to_ticks(config.supervisor.rest_time_s + config.host.settle_s,
                                  config.dsp.period_ns), progress)
    pump.host = host = PcHost(config, trajectory, step=step, duration_s=duration_s,
                              sink=sink, clock=clock, wait=pump.wait)
    board = create_board(config, timing="lockstep")
    dsp_side = None
    try:
        board.configure(clock.now_ns())          # homed at the reference pose
        dsp_side = Dpram.create(config.dpram, Side.DSP)
        pump.loop = ServoLoop(config, board, dsp_side, clock=clock)
        board.activate()
        pump.loop.serve(IDLE_TICKS)
        pump.ticks = IDLE_TICKS
        # The attach judges the DSP's liveness on the wall clock: one beat of that, then the
        # DSP's next tick beats virtual time again (both sides' own checks compare virtual).
        dsp_side.beat(now_ns())
        report = host.run_checked()
    finally:
        board.close()
        if dsp_side is not None:
            dsp_side.close()
    report.ticks = pump.ticks
    report.wall_s = time.perf_counter() - wall0
    if progress is not None:
        progress(pump.ticks, pump.ticks)
    return report
