"""The PC process's shell: attach, check, approach, feed, run the model cycle, stop, detach.

``PcHost(config, trajectory, step=False, duration_s=None, open_publisher=None, sink=None)
.run()`` returns a ``RunReport``; every refusal
before motion raises (nothing was pushed, nothing armed): ``Infeasible`` with the
feasibility report, ``StartupError`` when no DSP runs. While running it wakes on the
doorbell (no spinning), beats its heartbeat every wake, keeps the FIFO ahead, drains the
telemetry ring (model age into a histogram, batches to zenoh) and watches the DSP: a HOLD is
resumed (``_resume``: re-planned from where the platform stands, up to ``[host]
max_resumes`` times, each in ``RunReport.resumes``), FAULT or a HOLD beyond that ends the
run with the faults named; a stop request (``request_stop``, e.g. from SIGINT) or the plan's
end posts STOP and waits for IDLE. The DSP stays up.

``sink`` (the run-log sink: ``telemetry(rows)``, ``dynamics(rows)``) gets every TELEMETRY
row drained and every model as ModelCycle writes it. ``clock`` (shared.clock) and ``wait``
(``wait(timeout_ns) -> bool`` in place of the doorbell's) are the lock-step harness's: it
passes its virtual clock and a wait that serves the DSP's next tick (pc_host.lockstep).
``realtime`` (default: no clock injected) runs the sink and zenoh on a worker thread
(``Offload``) and the feeding thread at ``[host] rt_priority`` for the run.
"""

from __future__ import annotations

import dataclasses
import os
import time
from dataclasses import dataclass, field

import numpy as np

from pc_host.feasibility import FeasibilityReport, check_trajectory
from pc_host.feasibility._report import RMS_FORCE
from pc_host.host._cycle import ModelCycle
from pc_host.host._feed import Feeder
from pc_host.host._offload import Offload, SinkShell
from pc_host.host._plan import Phase, RunPlan
from pc_host.host._priority import FeedingPriority
from shared.clock import WallClock, seconds_to_ns, seconds_to_ticks
from shared.dpram import (
    Command,
    CommandResult,
    Dpram,
    Refusal,
    Side,
    Status,
    segment_path,
    unpack_command,
)
from shared.dynamics import PcCycle
from shared.errors import OperationError, SpmError, SpmTimeoutError, StartupError
from shared.kinematics import Kinematics
from shared.latency import Quantiles, new_histogram, record_all
from shared.records import SERVO_FEEDBACK, TELEMETRY
from shared.servo_states import (
    ServoState,
    fault_names,
    pc_model_rows,
    split_names,
    state_name,
)

# The first setpoint is for the tick after the latest feedback once ARMED: the tick that takes
# the RUN posted right after the pre-fill. The DSP pops from the tick that takes RUN (dsp_node
# ServoLoop.tick, ServoCore.wants_setpoint) and refuses, counted, every setpoint stamped for a
# tick already served, so the stamps are its ticks exactly when no tick falls between that
# feedback and the RUN (always in lock-step); in real time each tick that does drops the first
# setpoint: the plan is entered that many ticks in. It starts at rest at the present pose, so
# a few ticks are a few um; a RUN whose first setpoint is beyond [supervisor]
# start_tolerance_m (a pre-fill slower than the ticks) is refused.
START_LEAD_TICKS = 1
_DRAIN_ROWS = 1024
_LIVENESS_S = 0.1
# A PC loop gap (one wake to the next) longer than this is a stall, listed in the report (at
# most _STALLS_KEPT of them; all counted). The loop wakes every tick, 10 ms at the latest.
_STALL_S = 0.02
_STALLS_KEPT = 50
# A rejoin after HOLD whose RUN the DSP refuses for starting mid-move (the PC lost its CPU
# between its reading of the DSP's tick and the RUN) is planned again, up to this many times.
_RUN_TRIES = 3


class Infeasible(SpmError, ValueError):
    """The trajectory (or the run planned from it) fails ``spm check``; nothing moved."""

    def __init__(self, report: FeasibilityReport, what: str):
        self.report = report
        super().__init__(f"{what} is not feasible: " + "; ".join(
            f.describe() for f in report.violations))


def require_feasible(config, trajectory, what: str, whole_run: bool = True) -> None:
    """``spm check`` of ``trajectory`` (or a RunPlan); raises Infeasible naming ``what``.
    ``whole_run=False``: ``trajectory`` is the remainder of a run already checked whole (a
    rejoin after HOLD): the rated (RMS) force, a figure of the whole run, is not asked of it
    (a window of the paper's later part alone came to 240.9 N against 240 N after two
    resumes); every limit at an instant (stroke, speed, acceleration, peak force, the FK's
    condition) is."""
    report = check_trajectory(config, trajectory)
    if not whole_run:
        report = dataclasses.replace(report, findings=tuple(
            f for f in report.findings if f.quantity != RMS_FORCE))
    if not report.feasible:
        raise Infeasible(report, what)


@dataclass
class RunReport:
    """What a run did. ``exit_code`` 0: ran to the end; 1: the DSP held, faulted or left."""

    outcome: str = ""
    exit_code: int = 0
    state: str = ""
    faults: list[str] = field(default_factory=list)
    phases: dict = field(default_factory=dict)      # phase -> [first tick, last tick]
    pushed: int = 0
    models: int = 0
    cycle_ns: dict = field(default_factory=dict)
    model_age_ticks: dict = field(default_factory=dict)
    cpu_share: float = 0.0
    telemetry_read: int = 0
    telemetry_lost: int = 0
    max_error_m: dict = field(default_factory=dict)   # phase -> max |e| over the legs, m
    ticks: int = 0          # DSP ticks from the present pose's feedback to the end (lock-step:
                            # every tick the harness served)
    wall_s: float = 0.0     # wall time of the run, s
    # Each HOLD resumed: at_s (since RUN, s), dsp_tick, cause (fault names new with it),
    # plan_s (plan time held at), held_s (HOLD seen -> RUN taken), withdrawn (setpoints taken
    # back from the FIFO), rejoin [first tick, last tick] of the REJOIN move.
    resumes: list = field(default_factory=list)
    stalls: list = field(default_factory=list)   # PC loop gaps > _STALL_S: at_s, gap_s
    stall_count: int = 0
    longest_gap_s: float = 0.0  # the longest PC loop gap while feeding, s
    offload_dropped: int = 0    # sink/zenoh hand-overs dropped (the worker was behind)
    feeding_priority: str = ""  # the feeding thread's scheduling ("" lock-step)
    last_tick: int = -1     # the DSP's latest tick the PC saw (-1: none): which phases ran


class PcHost:
    def __init__(self, config, trajectory, step: bool = False, duration_s: float | None = None,
                 open_publisher=None, log=None, sink=None, clock=None, wait=None,
                 realtime: bool | None = None):
        self.config, self.trajectory, self.step = config, trajectory, step
        self.duration_s = duration_s
        self.plan: RunPlan | None = None
        self.kin = Kinematics(config.geometry)
        self.period_ns = config.dsp.period_ns
        self.open_publisher = open_publisher    # called after the attach: zenoh after any fork
        self.publisher = None
        self.log = log or (lambda msg: None)
        self.sink = sink
        self.clock = clock or WallClock()
        self._bell_wait = wait
        self.realtime = clock is None if realtime is None else bool(realtime)
        self._out = SinkShell()      # the sink and zenoh, inline or offloaded (run_checked)
        self._cycle: ModelCycle | None = None    # runs on every wake once it exists
        self._stop = False
        self._feeding: Feeder | None = None     # the feeder of the plan being fed
        self._pushed = 0        # setpoints the DSP took from the feeders before this one
        self._faults_seen = 0   # the fault word when the DSP last took RUN
        self._loop_start_ns = 0  # when the feeding loop began (the stalls' at_s count from it)
        self.report = RunReport()
        self.dpram: Dpram | None = None

    def request_stop(self) -> None:
        """Bring the platform to rest and end (safe from a signal handler)."""
        self._stop = True

    # ---- before motion -----------------------------------------------------------------------
    def check(self) -> None:
        """``spm check`` of the trajectory as given; raises Infeasible."""
        require_feasible(self.config, self.trajectory, f"trajectory {self.trajectory.name}")

    def attach(self) -> Dpram:
        cfg = self.config.dpram
        try:
            self.dpram = Dpram.attach(cfg, Side.PC)
        except StartupError as e:
            if os.path.exists(segment_path(cfg.instance)):   # a DSP, refusing this PC
                raise StartupError(f"cannot attach to the DSP of instance {cfg.instance!r}: "
                                   f"{e}") from None
            raise StartupError(f"no DSP is running for instance {cfg.instance!r} (start it "
                               f"with spm dsp): {e}") from None
        dp = self.dpram
        dp.beat(self.clock.now_ns())
        if self._bell_wait is None:
            self._bell_wait = dp.bell.wait
        try:
            # A clean hand-over: nothing of an earlier PC's run (FIFO, command, model) is used.
            problem = dp.peer_problem(max(ServoState))
            if problem:
                raise StartupError(f"dual-port RAM {dp.segment.path}: {problem} (a corrupt "
                                   "segment); refused")
            session = dp.open_session()
            self._wait(f"take over session {session}", dp.session_taken)
        except BaseException:
            dp.close()
            raise
        return dp

    def _wait(self, what: str, done, timeout_s: float | None = None):
        """Beat and wait on the bell until ``done()`` is true (returns its value)."""
        now_ns = self.clock.now_ns
        deadline = now_ns() + seconds_to_ns(timeout_s or self.config.host.command_timeout_s)
        while True:
            self.dpram.beat(now_ns())
            value = done()
            if value:
                return value
            if now_ns() > deadline:
                raise SpmTimeoutError(f"DSP: {what}: not within "
                                      f"{timeout_s or self.config.host.command_timeout_s:g} s "
                                      f"(its state: {self._state_name()})")
            self._wake(2_000_000)

    def _wake(self, timeout_ns: int) -> None:
        """Wait on the bell; then the model cycle (once it runs): from the present pose on,
        the DSP gets a model of every feedback, also while ARMED and STOPPING."""
        rang = self._bell_wait(timeout_ns)
        cycle = self._cycle
        if cycle is not None:
            if rang:
                cycle.on_wake()
            cycle.release(self.clock.now_ns())

    def _state_name(self) -> str:
        return state_name(self.dpram.peer_state())

    def command(self, cmd: Command) -> None:
        """Post ``cmd`` and wait for the DSP's acknowledgement; OperationError if refused."""
        serial = self.dpram.post_command(cmd)

        def answered():
            s, _, result = unpack_command(self.dpram.peer_command())
            return result if s == serial and result != CommandResult.PENDING else None
        result = self._wait(f"acknowledge {cmd.name}", answered)
        if result != CommandResult.ACCEPTED:
            raise OperationError(f"DSP refused {cmd.name} in state {self._state_name()}: "
                                 f"{self.dpram.peer_refusal()}")

    def present_pose(self, pc: PcCycle) -> tuple[np.ndarray, int]:
        """FK of a fresh feedback: (pose (6,) m and rad, its tick). Once the model cycle
        runs, it reads each new feedback first (at every wake), so a read of the mailbox
        here would find it seen (SAME) wake after wake: its latest feedback is the fresh one
        then (a rejoin planned again after a refusal timed out so: its test failed 2 of 5)."""
        cycle = self._cycle
        if cycle is not None:
            seen = cycle.latest_tick
            self._wait("publish its feedback", lambda: cycle.latest_tick > seen)
            return self._pose_of(pc, cycle.feedback)
        fb = np.zeros((), SERVO_FEEDBACK)
        self._wait("publish its feedback", lambda: self.dpram.feedback.read(fb) == Status.OK)
        return self._pose_of(pc, fb)

    @staticmethod
    def _pose_of(pc: PcCycle, fb) -> tuple[np.ndarray, int]:
        """FK of the feedback ``fb`` (a SERVO_FEEDBACK record): (pose (6,), its tick);
        OperationError naming the legs when it fails."""
        rec = PcCycle.new_record()
        pc.step_into(fb["l_m"], fb["l_dot_mps"], rec, int(fb["tick"]))
        if not rec["valid"]:
            raise OperationError(f"forward kinematics of the DSP's feedback failed (status "
                                 f"{int(rec['fk_status'])}, legs {fb['l_m'].tolist()} m)")
        return rec["pose_m_rad"].copy(), int(fb["tick"])

    # ---- the run -----------------------------------------------------------------------------
    def run(self) -> RunReport:
        self.check()
        return self.run_checked()

    def run_checked(self) -> RunReport:
        """``run`` after the caller's own ``check()`` (the lock-step harness checks before it
        creates the DSP's segment, so that the attach finds the DSP's heartbeat fresh)."""
        wall0 = time.perf_counter()
        rep, host = self.report, self.config.host
        self.attach()
        offload = None
        try:
            if self.open_publisher is not None:
                self.publisher = self.open_publisher()
            # The worker first: it keeps the ordinary priority the feeding thread then leaves.
            offload = Offload() if self.realtime else None
            self._out = SinkShell(self.sink, self.publisher, offload)
            with FeedingPriority(host.rt_priority if self.realtime else 0) as prio:
                if prio.refused:
                    self.log("warning: the PC's feeding thread runs at the ordinary priority "
                             f"(refused: {'; '.join(prio.refused)})")
                rep.feeding_priority = ("" if not self.realtime else "SCHED_OTHER (refused)"
                                        if prio.refused else f"SCHED_FIFO {prio.priority}"
                                        if prio.priority else "SCHED_OTHER")
                return self._run()
        finally:
            rep.wall_s = time.perf_counter() - wall0
            try:
                if offload is not None:
                    try:
                        self._out.flush()
                        offload.close()
                    finally:
                        rep.offload_dropped = offload.dropped
            finally:
                self.dpram.close_session()
                self.dpram.close()
                if self.publisher is not None:
                    self.publisher.close()

    def _run(self) -> RunReport:
        rep, dp, host = self.report, self.dpram, self.config.host
        state = self._wait("reach IDLE", lambda: dp.peer_state() in (
            ServoState.IDLE, ServoState.FAULT) and dp.peer_state())
        if state == ServoState.FAULT:
            return self._ended("the DSP is in FAULT", 1)
        pc = PcCycle(self.config.machine, self.config.kinematics)
        pose, tick = self.present_pose(pc)
        first_tick = tick
        # One model a feedback, a feedback a tick at most: the queue holds a delay's worth
        # (with 64 slots, a delay of 100 ticks overwrote each model before its release).
        slots = max(64, seconds_to_ticks(host.model_delay_s, self.period_ns) + 16)
        self._cycle = cycle = ModelCycle(dp, pc, seconds_to_ns(host.model_delay_s),
                                         slots=slots, clock=self.clock,
                                         sink=self._out if self.sink is not None else None)
        self.plan = plan = RunPlan(self.trajectory, pose, self.config, self.kin,
                                   step=self.step, duration_s=self.duration_s)
        require_feasible(self.config, plan, "the run (approach, trajectory, stop)")
        self.command(Command.ARM)
        try:
            # The start model's age counts from tick -1: RUN before a model would hold at once
            # (MODEL_TOO_OLD) on a DSP up for longer than supervisor.model_max_age_s.
            self._wait("take a first model", lambda: cycle.written > 0)
            # From this read to the RUN: as little as may be (see START_LEAD_TICKS).
            tick = self._latest_tick(tick)  # the ARM took ticks: start after the DSP's latest
            feeder = self._feeder(plan, tick)
            self._note_phases(feeder)
            feeder.top_up(tick)
            self.command(Command.RUN)
            self._faults_seen = dp.peer_faults()
            self.log(f"running {self.trajectory.name}: ticks {feeder.tick0}..{feeder.last_tick}")
            self._feeding = feeder
            try:
                self._loop(cycle)
            finally:
                rep.pushed, rep.models = self._pushed + self._feeding.pushed, cycle.models
                rep.ticks = max(0, cycle.latest_tick - first_tick)
                rep.last_tick = cycle.latest_tick
                rep.cycle_ns = Quantiles.of(cycle.cycle_ns).as_dict()
        except BaseException:
            self._finish()      # never leave the platform armed behind an error
            raise
        return rep

    def _latest_tick(self, tick: int) -> int:
        """The DSP's latest tick, read from the feedback mailbox now (``tick`` if it holds
        none later): a feeder's start, read as close to its RUN as may be, after any planning
        (see START_LEAD_TICKS: each tick served between this read and the RUN enters the
        plan one setpoint later)."""
        fb = np.zeros((), SERVO_FEEDBACK)
        if self.dpram.feedback.read(fb) in (Status.OK, Status.SAME):
            return max(tick, int(fb["tick"]))
        return tick

    def _feeder(self, plan: RunPlan, tick: int) -> Feeder:
        """A feeder of ``plan`` from the tick after ``tick`` (the DSP's latest)."""
        lookahead = min(max(1, seconds_to_ticks(self.config.host.lookahead_s, self.period_ns)),
                        self.config.dpram.fifo_capacity - 1)
        return Feeder(self.dpram.setpoints, plan, self.kin, self.period_ns,
                      tick + START_LEAD_TICKS, lookahead)

    def _note_phases(self, feeder: Feeder) -> None:
        """The report's phase tick ranges from ``feeder``'s plan: a phase seen before (a
        resumed run) keeps its first tick and takes the new last one."""
        phases = self.report.phases
        for phase in Phase:
            span = feeder.plan.phase_span(phase)
            if span:
                name = phase.name.lower()
                a, b = (feeder.tick0 + seconds_to_ticks(t, self.period_ns) for t in span)
                phases[name] = [phases[name][0] if name in phases and phase is not
                                Phase.REJOIN else a, b]

    def _loop(self, cycle: ModelCycle) -> None:
        rep, dp, tel = self.report, self.dpram, self.config.telemetry
        now_ns = self.clock.now_ns
        wake_ns = seconds_to_ns(self.config.host.wake_timeout_s)
        stall_ns = seconds_to_ns(_STALL_S)
        batch = np.zeros(_DRAIN_ROWS, TELEMETRY)
        age = new_histogram()
        errors = {name: 0.0 for name in rep.phases}
        spans = [(name, a, b) for name, (a, b) in rep.phases.items()]
        next_drain = next_status = next_alive = start = last = now_ns()
        self._loop_start_ns = start
        # The PC's own bound on a DSP that stops ticking while its heartbeat looks fresh (a
        # hung loop, a heartbeat misread): no new feedback for as long as a silent heartbeat
        # would take and one liveness check more (so that a silent heartbeat is named first),
        # the PC awake all that time, ends the run. A gap of the PC's own (a stall) starts
        # the count again: it was not looking.
        silent_s = self.config.dpram.heartbeat_timeout_s + _LIVENESS_S
        silent_ns = seconds_to_ns(silent_s)
        tick_seen, tick_since = cycle.latest_tick, start
        cpu0, wall0 = time.process_time_ns(), time.perf_counter_ns()   # CPU per wall time
        gone = False        # the DSP stopped beating: no STOP to wait for, its state unknown
        while True:
            feeder = self._feeding
            due = cycle.next_due_ns()
            timeout = wake_ns if due is None else max(0, min(wake_ns, due - now_ns()))
            self._wake(timeout)
            now = now_ns()
            dp.beat(now)
            if now - last > stall_ns:
                self._stall(now - start, now - last)
                tick_since = now
            last = now
            if cycle.latest_tick != tick_seen:
                tick_seen, tick_since = cycle.latest_tick, now
            state = dp.peer_state()
            if (state == ServoState.HOLD and not self._stop
                    and len(rep.resumes) < self.config.host.max_resumes):
                if not self._resume(cycle, (now - start) * 1e-9):
                    break
                errors.update({n: 0.0 for n in rep.phases if n not in errors})
                spans = [(name, a, b) for name, (a, b) in rep.phases.items()]
                last = tick_since = now_ns()
                tick_seen = cycle.latest_tick
                continue
            if state not in (ServoState.RUNNING, ServoState.ARMED):
                # HOLD, FAULT, or a stop of its own (STOPPING, IDLE: e.g. it lost the PC)
                faults = fault_names(dp.peer_faults())
                resumed = (f" (after {len(rep.resumes)} resumed, [host] max_resumes "
                           f"{self.config.host.max_resumes})"
                           if state == ServoState.HOLD and rep.resumes else "")
                self._ended(f"the DSP went to {self._state_name()}"
                            + (f": {', '.join(faults)}" if faults else "") + resumed, 1)
                break
            feeder.top_up(cycle.latest_tick)
            if now >= next_drain:
                next_drain = now + seconds_to_ns(tel.batch_s)
                self._drain(batch, age, errors, spans)
            if now >= next_status:
                next_status = now + seconds_to_ns(tel.status_s)
                self._publish_status(feeder, cycle, "running")
            if now >= next_alive:
                next_alive = now + seconds_to_ns(_LIVENESS_S)
                if not dp.peer_alive(now):
                    self._ended("the DSP stopped (no heartbeat)", 1)
                    gone = True
                    break
                if now - tick_since > silent_ns:
                    self._ended(f"the DSP stopped ticking: no feedback after tick {tick_seen} "
                                f"for {(now - tick_since) * 1e-9:.2f} s, its heartbeat fresh "
                                f"(the limit: [dpram] heartbeat_timeout_s + {_LIVENESS_S:g} s "
                                f"= {silent_s:g} s)", 1)
                    break
            if self._stop:
                self._ended("stopped on request", 0)
                break
            if feeder.done and cycle.latest_tick >= feeder.end_tick:
                self._ended("done", 0)
                break
        rep.cpu_share = (time.process_time_ns() - cpu0) / max(1, time.perf_counter_ns() - wall0)
        if not gone:
            self._finish()
        rep.state = (f"state unknown, its last word {self._state_name()}" if gone
                     else self._state_name())
        # Also after a loss: the ring is in the segment, its rows up to the loss are there.
        self._drain(batch, age, errors, spans)
        rep.model_age_ticks = Quantiles.of(age).as_dict()
        rep.max_error_m = errors
        rep.outcome += self._resumed_note()
        self._publish_status(self._feeding, cycle, rep.outcome)

    def _resumed_note(self) -> str:
        n = len(self.report.resumes)
        if not n:
            return ""
        held = ", ".join(f"{r['held_s']:.2f} s on {'+'.join(r['cause'])}"
                         for r in self.report.resumes)
        return f" (resumed from {n} HOLD{'s' if n > 1 else ''}: {held})"

    def _stall(self, at_ns: int, gap_ns: int) -> None:
        rep = self.report
        rep.stall_count += 1
        rep.longest_gap_s = max(rep.longest_gap_s, gap_ns * 1e-9)
        if len(rep.stalls) < _STALLS_KEPT:
            rep.stalls.append({"at_s": round(at_ns * 1e-9, 4), "gap_s": round(gap_ns * 1e-9, 4)})

    def _resume(self, cycle: ModelCycle, at_s: float) -> bool:
        """The DSP holds: wait for the platform at rest (a fresh model in the mailbox), take
        the setpoints left in the FIFO back, re-plan from the measured pose (the hold need
        not stand at the last setpoint: the FK of the legs says where it is) onto the plan's
        remainder from the last setpoint taken, and RUN again. False when the run ended
        instead (the DSP left HOLD, did not come to rest, the rejoin is not feasible, or a
        stop was asked), its outcome set."""
        rep, dp, host = self.report, self.dpram, self.config.host
        feeder, now_ns = self._feeding, self.clock.now_ns
        seen_ns, hold_tick = now_ns(), cycle.latest_tick
        # What held it: the faults new since the last RUN (the word is latched until the next
        # ARM), without the warnings (MODEL_STALE, OVERRUN: they do not hold).
        faults = dp.peer_faults()
        cause = (split_names(faults & ~self._faults_seen)[0] or split_names(faults)[0]
                 or ["HOLD"])
        self.log(f"the DSP went to HOLD ({', '.join(cause)}) at tick {hold_tick}: resuming "
                 f"({len(rep.resumes) + 1} of [host] max_resumes {host.max_resumes})")
        rest_mps = self.config.supervisor.rest_speed_mps
        rest_ns = seconds_to_ns(self.config.supervisor.rest_time_s)
        deadline = seen_ns + seconds_to_ns(host.command_timeout_s)
        written, still_since = cycle.written, None
        stall_ns, last = seconds_to_ns(_STALL_S), seen_ns
        while True:                      # at rest for rest_time_s, with a model of it
            self._wake(2_000_000)
            now = now_ns()
            dp.beat(now)
            if now - last > stall_ns:    # a stall while holding is a stall all the same
                self._stall(now - self._loop_start_ns, now - last)
            last = now
            if dp.peer_state() != ServoState.HOLD:
                faults = fault_names(dp.peer_faults())
                self._ended(f"the DSP went to {self._state_name()} while holding"
                            + (f": {', '.join(faults)}" if faults else ""), 1)
                return False
            if self._stop:
                self._ended("stopped on request", 0)
                return False
            if np.abs(cycle.feedback["l_dot_mps"]).max() >= rest_mps:
                still_since = None
            elif still_since is None:
                still_since = now
            if (still_since is not None and now - still_since >= rest_ns
                    and cycle.written > written):
                break
            if now > deadline:
                self._ended(f"the DSP went to HOLD ({', '.join(cause)}) and the platform did "
                            f"not come to rest within {host.command_timeout_s:g} s", 1)
                return False
        withdrawn = dp.setpoints.withdraw()     # HOLD, no RUN posted: the DSP does not pop
        taken = feeder.pushed - withdrawn       # setpoints the DSP consumed
        plan_s = max(0, taken - 1) * self.period_ns * 1e-9
        pose, tick = self._pose_of(cycle.pc, cycle.feedback)    # the latest feedback read
        self._pushed += taken
        for attempt in range(1, _RUN_TRIES + 1):
            try:
                plan = feeder.plan.rejoined(pose, plan_s, self.config, self.kin)
                require_feasible(self.config, plan, "the rejoin after HOLD", whole_run=False)
            except Infeasible as e:
                self._ended(f"the DSP went to HOLD ({', '.join(cause)}); {e}", 1)
                return False
            # The plan took time, and the PC may have lost its CPU since the feedback read:
            # the rejoin starts after the DSP's tick of now, not of then.
            tick = self._latest_tick(tick)
            fresh = self._feeder(plan, tick)
            fresh.top_up(tick)
            try:
                self.command(Command.RUN)
                break
            except OperationError:
                # Posted too late all the same (a stall between the read and the RUN): the
                # DSP refused to start mid-move and emptied the FIFO; plan again from now.
                if (attempt == _RUN_TRIES or dp.peer_refusal_reason()
                        not in (Refusal.START_SPEED, Refusal.START_DISTANCE)):
                    raise
                self.log(f"the DSP refused the rejoin ({dp.peer_refusal()}): planning it "
                         f"again ({attempt + 1} of {_RUN_TRIES})")
                pose, tick = self.present_pose(cycle.pc)
        self._feeding, self.plan = fresh, plan
        self._faults_seen = dp.peer_faults()
        self._note_phases(fresh)
        rejoin = rep.phases["rejoin"]
        rep.resumes.append({"at_s": round(at_s, 4), "dsp_tick": hold_tick, "cause": cause,
                            "plan_s": round(plan_s, 4),
                            "held_s": round((now_ns() - seen_ns) * 1e-9, 4),
                            "withdrawn": int(withdrawn), "rejoin": list(rejoin)})
        self.log(f"resumed: rejoining the plan at {plan_s:.3f} s over ticks "
                 f"{rejoin[0]}..{rejoin[1]}")
        return True

    def _publish_status(self, feeder: Feeder, cycle: ModelCycle, what: str) -> None:
        """The PC's status to zenoh and to a sink that takes it (the live dashboard)."""
        self._out.status(self._status(feeder, cycle, what))

    def _drain(self, batch, age, errors, spans) -> None:
        rep, ring = self.report, self.dpram.telemetry
        while True:
            n = ring.drain(batch)
            if n <= 0:
                break
            rows = batch[:n]
            rep.telemetry_read += n
            self._out.telemetry(rows, ring.lost)
            running = rows["feedback"]["state"] == ServoState.RUNNING
            # A handful of distinct ages per batch: one call per value, not per row.
            record_all(age, rows["status"]["model_age_ticks"][pc_model_rows(rows)])
            ticks = rows["setpoint"]["tick"]
            e = np.abs(rows["feedback"]["e_m"]).max(axis=1)
            for name, a, b in spans:
                inside = running & (ticks >= a) & (ticks <= b)
                if inside.any():
                    errors[name] = max(errors[name], float(e[inside].max()))
            if n < batch.size:
                break
        rep.telemetry_lost = ring.lost

    def _status(self, feeder: Feeder, cycle: ModelCycle, what: str) -> dict:
        return {"state": what, "dsp_tick": cycle.latest_tick, "pushed": feeder.pushed,
                "last_tick": feeder.last_tick, "phases": self.report.phases,
                "models": cycle.models, "cycle_ns": Quantiles.of(cycle.cycle_ns).as_dict(),
                "telemetry_lost": self.dpram.telemetry.lost}

    def _ended(self, outcome: str, code: int) -> RunReport:
        rep = self.report
        rep.outcome, rep.exit_code = outcome, code
        rep.state = self._state_name()
        rep.faults = fault_names(self.dpram.peer_faults())
        return rep

    def _finish(self) -> None:
        """STOP where the amplifiers may be on, then wait for IDLE (FAULT stays FAULT)."""
        dp = self.dpram
        if dp.peer_state() in (ServoState.ARMED, ServoState.RUNNING, ServoState.HOLD,
                               ServoState.STOPPING):
            try:
                self.command(Command.STOP)
                self._wait("come to rest (IDLE)", lambda: dp.peer_state() in (
                    ServoState.IDLE, ServoState.FAULT), timeout_s=10 * self.config.host.
                    command_timeout_s)
            except SpmError as e:
                self.report.outcome += f"; stop: {e}"
                self.report.exit_code = 1
