"""The PC process's shell: attach, check, approach, feed, run the model cycle, stop, detach.

``PcHost(config, trajectory, step=False, duration_s=None, open_publisher=None, sink=None)
.run()`` returns a ``RunReport``; every refusal
before motion raises (nothing was pushed, nothing armed): ``Infeasible`` with the
feasibility report, ``StartupError`` when no DSP runs. While running it wakes on the
doorbell (no spinning), beats its heartbeat every wake, keeps the FIFO ahead, drains the
telemetry ring (model age into a histogram, batches to zenoh) and watches the DSP: HOLD or
FAULT ends the run with the faults named; a stop request (``request_stop``, e.g. from
SIGINT) or the plan's end posts STOP and waits for IDLE. The DSP stays up.

``sink`` (the run-log sink: ``telemetry(rows)``, ``dynamics(rows)``) gets every TELEMETRY
row drained and every model as ModelCycle writes it. ``clock`` (shared.clock) and ``wait``
(``wait(timeout_ns) -> bool`` in place of the doorbell's) are the lock-step harness's: it
passes its virtual clock and a wait that serves the DSP's next tick (pc_host.lockstep).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from pc_host.feasibility import FeasibilityReport, check_trajectory
from pc_host.host._cycle import ModelCycle
from pc_host.host._feed import Feeder
from pc_host.host._plan import Phase, RunPlan
from shared.clock import WallClock, seconds_to_ns, seconds_to_ticks
from shared.dpram import Command, CommandResult, Dpram, Side, Status, unpack_command
from shared.dynamics import PcCycle
from shared.errors import OperationError, SpmError, SpmTimeoutError, StartupError
from shared.kinematics import Kinematics
from shared.latency import Quantiles, new_histogram, record_all
from shared.records import SERVO_FEEDBACK, TELEMETRY
from shared.servo_states import ServoState, fault_names, pc_model_rows, state_name
from shared.telemetry_codec import encode_batch, encode_status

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


class Infeasible(SpmError, ValueError):
    """The trajectory (or the run planned from it) fails ``spm check``; nothing moved."""

    def __init__(self, report: FeasibilityReport, what: str):
        self.report = report
        super().__init__(f"{what} is not feasible: " + "; ".join(
            f.describe() for f in report.violations))


def require_feasible(config, trajectory, what: str) -> None:
    """``spm check`` of ``trajectory`` (or a RunPlan); raises Infeasible naming ``what``."""
    report = check_trajectory(config, trajectory)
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


class PcHost:
    def __init__(self, config, trajectory, step: bool = False, duration_s: float | None = None,
                 open_publisher=None, log=None, sink=None, clock=None, wait=None):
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
        self._cycle: ModelCycle | None = None    # runs on every wake once it exists
        self._stop = False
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
        """FK of a fresh feedback: (pose (6,) m and rad, its tick)."""
        fb, rec = np.zeros((), SERVO_FEEDBACK), PcCycle.new_record()
        self._wait("publish its feedback", lambda: self.dpram.feedback.read(fb) == Status.OK)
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
        self.attach()
        try:
            if self.open_publisher is not None:
                self.publisher = self.open_publisher()
            return self._run()
        finally:
            self.report.wall_s = time.perf_counter() - wall0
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
        self._cycle = cycle = ModelCycle(dp, pc, seconds_to_ns(host.model_delay_s),
                                         clock=self.clock, sink=self.sink)
        self.plan = plan = RunPlan(self.trajectory, pose, self.config, self.kin,
                                   step=self.step, duration_s=self.duration_s)
        require_feasible(self.config, plan, "the run (approach, trajectory, stop)")
        self.command(Command.ARM)
        try:
            # The start model's age counts from tick -1: RUN before a model would hold at once
            # (MODEL_TOO_OLD) on a DSP up for longer than supervisor.model_max_age_s.
            self._wait("take a first model", lambda: cycle.written > 0)
            fb = np.zeros((), SERVO_FEEDBACK)
            # From this read to the RUN: as little as may be (see START_LEAD_TICKS).
            if dp.feedback.read(fb) in (Status.OK, Status.SAME):
                tick = int(fb["tick"])      # the ARM took ticks: start after the DSP's latest
            lookahead = min(max(1, seconds_to_ticks(host.lookahead_s, self.period_ns)),
                            self.config.dpram.fifo_capacity - 1)
            feeder = Feeder(dp.setpoints, plan, self.kin, self.period_ns,
                            tick + START_LEAD_TICKS, lookahead)
            for phase in Phase:
                span = plan.phase_span(phase)
                if span:
                    rep.phases[phase.name.lower()] = [
                        feeder.tick0 + seconds_to_ticks(span[0], self.period_ns),
                        feeder.tick0 + seconds_to_ticks(span[1], self.period_ns)]
            feeder.top_up(tick)
            self.command(Command.RUN)
            self.log(f"running {self.trajectory.name}: ticks {feeder.tick0}..{feeder.last_tick}")
            try:
                self._loop(feeder, cycle)
            finally:
                rep.pushed, rep.models = feeder.pushed, cycle.models
                rep.ticks = max(0, cycle.latest_tick - first_tick)
                rep.cycle_ns = Quantiles.of(cycle.cycle_ns).as_dict()
        except BaseException:
            self._finish()      # never leave the platform armed behind an error
            raise
        return rep

    def _loop(self, feeder: Feeder, cycle: ModelCycle) -> None:
        rep, dp, tel = self.report, self.dpram, self.config.telemetry
        now_ns = self.clock.now_ns
        wake_ns = seconds_to_ns(self.config.host.wake_timeout_s)
        batch = np.zeros(_DRAIN_ROWS, TELEMETRY)
        age = new_histogram()
        errors = {name: 0.0 for name in rep.phases}
        spans = [(name, a, b) for name, (a, b) in rep.phases.items()]
        next_drain = next_status = next_alive = now_ns()
        # The PC's own bound on a DSP that stops ticking with a heartbeat that looks fresh
        # (a wedged loop, a stamp written by something else): no new tick for the heartbeat
        # timeout ends the run as a dead heartbeat would.
        ticks_seen, ticks_ns = cycle.latest_tick, next_alive
        stuck_ns = seconds_to_ns(self.config.dpram.heartbeat_timeout_s)
        cpu0, wall0 = time.process_time_ns(), time.perf_counter_ns()   # CPU per wall time
        while True:
            due = cycle.next_due_ns()
            timeout = wake_ns if due is None else max(0, min(wake_ns, due - now_ns()))
            self._wake(timeout)
            now = now_ns()
            dp.beat(now)
            feeder.top_up(cycle.latest_tick)
            state = dp.peer_state()
            if state not in (ServoState.RUNNING, ServoState.ARMED):
                # HOLD, FAULT, or a stop of its own (STOPPING, IDLE: e.g. it lost the PC)
                faults = fault_names(dp.peer_faults())
                self._ended(f"the DSP went to {self._state_name()}"
                            + (f": {', '.join(faults)}" if faults else ""), 1)
                break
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
                    return
                if cycle.latest_tick != ticks_seen:
                    ticks_seen, ticks_ns = cycle.latest_tick, now
                elif now - ticks_ns > stuck_ns:
                    self._ended(f"the DSP stopped ticking (no tick after {ticks_seen} for "
                                f"{(now - ticks_ns) / 1e9:.3g} s, beyond [dpram] "
                                "heartbeat_timeout_s, its heartbeat fresh)", 1)
                    return
            if self._stop:
                self._ended("stopped on request", 0)
                break
            if feeder.done and cycle.latest_tick >= feeder.last_tick - feeder.lookahead // 2:
                self._ended("done", 0)
                break
        rep.cpu_share = (time.process_time_ns() - cpu0) / max(1, time.perf_counter_ns() - wall0)
        self._finish()
        rep.state = self._state_name()
        self._drain(batch, age, errors, spans)
        rep.model_age_ticks = Quantiles.of(age).as_dict()
        rep.max_error_m = errors
        self._publish_status(feeder, cycle, rep.outcome)

    def _publish_status(self, feeder: Feeder, cycle: ModelCycle, what: str) -> None:
        """The PC's status to zenoh and to a sink that takes it (the live dashboard)."""
        to_sink = getattr(self.sink, "status", None)
        if self.publisher is None and to_sink is None:
            return
        status = self._status(feeder, cycle, what)
        if self.publisher is not None:
            self.publisher.status(encode_status(status))
        if to_sink is not None:
            to_sink(status)

    def _drain(self, batch, age, errors, spans) -> None:
        rep, ring = self.report, self.dpram.telemetry
        while True:
            n = ring.drain(batch)
            if n <= 0:
                break
            rows = batch[:n]
            rep.telemetry_read += n
            if self.sink is not None:
                self.sink.telemetry(rows)
            running = rows["feedback"]["state"] == ServoState.RUNNING
            # A handful of distinct ages per batch: one call per value, not per row.
            record_all(age, rows["status"]["model_age_ticks"][pc_model_rows(rows)])
            ticks = rows["setpoint"]["tick"]
            e = np.abs(rows["feedback"]["e_m"]).max(axis=1)
            for name, a, b in spans:
                inside = running & (ticks >= a) & (ticks <= b)
                if inside.any():
                    errors[name] = max(errors[name], float(e[inside].max()))
            if self.publisher is not None:
                self.publisher.telemetry(encode_batch(rows, ring.lost))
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
