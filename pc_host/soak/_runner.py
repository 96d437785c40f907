"""``spm soak``'s sequence: one DSP process for the whole soak, the trajectory repeated by a
PC host a repetition, the floor measured between them, the soak folder at the end.

Each repetition is a ``spm pc``-like run (``pc_host.host.PcHost``: attach, approach from
rest at the present pose, track, stop at rest, detach) against the one DSP that
``pc_host.run.DspProcess`` started as ``spm run`` starts it. Why not one PC session that
loops the trajectory: the hand-over (attach, ARM, RUN, STOP, detach: what every user's
``spm pc`` does) is soaked too, a HOLD or FAULT ends one repetition and not the soak (a
FAULT is cleared with STOP before the next, as a PC that finds the DSP in FAULT does), every
repetition starts from rest exactly as a run does, and the PC's per-run state is released
each time, so that what grows is what outlives a run. After each one (its PC host released,
the garbage collected) both processes' resources are sampled "at rest": the growth verdicts
read these, one phase each time. Each repetition's and floor block's record goes to a
JSON-lines file of the folder as it ends (``_spill``), not into memory.

Between repetitions a floor block (``pc_host.soak._floor``) runs while the DSP idles: the
floor and the servo see the machine by turns. A new repetition starts only if the time left
holds one as long as the last; the rest of the time goes to the floor. A stop request
(Ctrl-C) ends the current repetition at rest; a repetition still running well past the
duration is stopped too.
"""

from __future__ import annotations

import gc
import time
from dataclasses import dataclass
from pathlib import Path

from pc_host.host import PcHost, Publisher
from pc_host.run import DspProcess, Tee
from pc_host.run._meta import run_meta
from pc_host.runlog import CONFIG_FILE, RunLog
from pc_host.soak._aggregate import SoakAggregate
from pc_host.soak._floor import FloorBlock, merge_block, run_block, tool_available
from pc_host.soak._hist import IntervalLog, warm_up
from pc_host.soak._resources import Sampler
from pc_host.soak._spill import RecordSpill
from shared.clock import now_ns
from shared.config import config_to_toml
from shared.dpram import Command
from shared.errors import SpmError
from shared.files import write_text_atomically
from shared.realtime import RealtimeOptions
from shared.servo_states import ServoState

LOG_MODES = ("full", "decimated", "none")
HLOGS = {"lateness_ns": "lateness.hlog", "exec_ns": "compute.hlog"}
FLOOR_HLOG = "floor.hlog"
REPETITIONS_FILE = "repetitions.jsonl"
FLOORS_FILE = "floor_blocks.jsonl"
_MIN_FLOOR_S, _MAX_FLOOR_S = 1.0, 30.0
_PROGRESS_S = 1.0


@dataclass
class SoakSettings:
    """``duration_s``: the soak's length (s); ``log``: full (every repetition's run folder
    under ``repetitions/``), decimated (aggregates and the worst stalls' rows) or none
    (aggregates only); ``interval_s``: the series' base interval; ``floor_share``: the
    share of the soak's time the floor gets; ``cyclictest``: the tool's path (None: the
    bare loop); ``plant``: default / nominal (for the record)."""

    duration_s: float
    log: str = "decimated"
    interval_s: float = 10.0
    floor_share: float = 0.2
    cyclictest: str | None = None
    plant: str = "default"
    telemetry: bool = True

    def __post_init__(self) -> None:
        if self.log not in LOG_MODES:
            raise ValueError(f"--log: found {self.log!r}, expected one of {', '.join(LOG_MODES)}")
        if not self.duration_s > 0:
            raise ValueError(f"--duration: found {self.duration_s:g} s, expected > 0")
        if not 0 <= self.floor_share < 1:
            raise ValueError(f"floor share: found {self.floor_share:g}, expected 0 <= share < 1")


class _Watch:
    """A sink beside the aggregate: the progress callback once a second, and a stop of the
    repetition once the soak's hard end has passed."""

    def __init__(self, soak, host):
        self.soak, self.host = soak, host
        self._next = 0

    def telemetry(self, rows) -> None:
        now = now_ns()
        if now >= self.soak.hard_end_ns:
            self.host.request_stop()
        if now >= self._next:
            self._next = now + int(_PROGRESS_S * 1e9)
            self.soak.report_progress()

    def dynamics(self, rows) -> None:
        pass


class Soak:
    """One ``spm soak``. ``run()`` returns the folder's summary (``soak.json``'s dict) with
    its exit code; ``request_stop()`` is safe from a signal handler. ``progress(snapshot)``
    gets a dict (elapsed_s, duration_s, repetitions, missed, stalls, worst_lateness_ns,
    held, floor_s, phase) about once a second."""

    def __init__(self, config, trajectory, folder: Path, settings: SoakSettings, *,
                 realtime: RealtimeOptions | None = None, progress=None, log=None,
                 ready_timeout_s: float = 180.0):
        self.config, self.trajectory, self.folder = config, trajectory, Path(folder)
        self.settings = settings
        self.realtime = realtime or RealtimeOptions()
        self.progress, self.log = progress, log or (lambda msg: None)
        self.ready_timeout_s = ready_timeout_s
        self._stop = False
        self._host: PcHost | None = None
        self.aggregate: SoakAggregate | None = None
        self.reps: RecordSpill | None = None     # each repetition's record, on disk
        self.floors: RecordSpill | None = None   # each floor block's figures, on disk
        self.floor_s = 0.0                  # the floor blocks' seconds so far
        self.floor_row = None               # their histograms merged (a recorder row)
        self._unspilled: dict | None = None  # the last repetition's record, before its rest
        self.t0_ns = self.end_ns = self.hard_end_ns = 0
        self._phase = "start"
        self.faults_between: list[dict] = []   # a FAULT found between repetitions: when

    def request_stop(self) -> None:
        self._stop = True
        if self._host is not None:
            self._host.request_stop()

    # ---- progress ----------------------------------------------------------------------
    def snapshot(self) -> dict:
        a = self.aggregate
        worst = max(int(a._row["lateness_max_ns"]), a.repetition_lateness_max_ns, 0) if a else 0
        return {"elapsed_s": (now_ns() - self.t0_ns) * 1e-9 if self.t0_ns else 0.0,
                "duration_s": self.settings.duration_s,
                "repetitions": a.repetitions_ended if a else 0, "missed": a.overruns if a else 0,
                "stalls": a.stalls if a else 0, "worst_lateness_ns": worst,
                "held": a.repetitions_held if a else 0,
                "floor_s": self.floor_s, "phase": self._phase}

    def report_progress(self) -> None:
        if self.progress is not None:
            self.progress(self.snapshot())

    # ---- the soak ----------------------------------------------------------------------
    def run(self) -> dict:
        from pc_host.soak._write import write_soak

        s, config = self.settings, self.config
        PcHost(config, self.trajectory).check()      # Infeasible: nothing created or started
        self._create_folder()
        self.reps = RecordSpill(self.folder / REPETITIONS_FILE)
        self.floors = RecordSpill(self.folder / FLOORS_FILE)
        warm_up()
        dsp = DspProcess(self.folder / CONFIG_FILE, self.folder / "dsp.log", config.dpram,
                         timing_file=self.folder / "dsp_timing.json", realtime=self.realtime)
        started = time.time()
        logs = {name: IntervalLog(self.folder / f, name, started) for name, f in HLOGS.items()}
        floor_log = IntervalLog(self.folder / FLOOR_HLOG, "floor lateness", started)
        outcome = ""
        try:
            if not self._stop:
                self.log(f"starting the DSP process (log: {dsp.log_file})")
                dsp.start(self.ready_timeout_s)
                self.log(f"DSP ready (pid {dsp.pid})")
            self.t0_ns = now_ns()
            self.end_ns = self.t0_ns + int(s.duration_s * 1e9)
            self.aggregate = SoakAggregate(config.dsp.period_ns, s.interval_s, self.t0_ns,
                                           sample=Sampler(dsp.pid).sample, intervals=logs,
                                           worst=0 if s.log == "none" else 16)
            outcome = self._repeat(dsp, floor_log)
        except BaseException as exc:
            outcome = f"{type(exc).__name__}: {exc}"
            raise
        finally:
            end = now_ns()
            if self.aggregate is not None:
                self.aggregate.close(end)       # its last resources sample: the DSP still up
            self._spill_repetition()            # one ended by an exception: no rest sample
            dsp_code = dsp.stop()
            if dsp_code not in (0, None):
                outcome += f"; the DSP process exited with code {dsp_code}"
            for lg in (*logs.values(), floor_log):
                lg.close()
            reps, floors = self.reps.read(), [FloorBlock(**f) for f in self.floors.read()]
            self.reps.close()
            self.floors.close()
            summary = write_soak(self.folder, config=config, trajectory=self.trajectory,
                                 settings=s, aggregate=self.aggregate, repetitions=reps,
                                 floors=floors,
                                 dsp_timing=dsp.timing(), outcome=outcome,
                                 faults_between=self.faults_between,
                                 floor_row=self.floor_row,
                                 started=started, stopped=self._stop,
                                 wall_s=(end - self.t0_ns) * 1e-9 if self.t0_ns else 0.0)
        return summary

    def _create_folder(self) -> None:
        folder = self.folder
        if folder.exists() and (not folder.is_dir() or any(folder.iterdir())):
            raise SpmError(f"soak folder {folder}: found an entry there, expected a new or "
                           "empty folder")
        folder.mkdir(parents=True, exist_ok=True)
        write_text_atomically(folder / CONFIG_FILE, config_to_toml(self.config))

    def _repeat(self, dsp: DspProcess, floor_log) -> str:
        """Repetitions and floor blocks until the duration, a stop, or a DSP gone."""
        s, last_wall_s, index = self.settings, 0.0, 0
        while not self._stop:
            left_s = (self.end_ns - now_ns()) * 1e-9
            if index and left_s < last_wall_s:
                if left_s > _MIN_FLOOR_S and s.floor_share > 0:
                    self._floor(left_s, floor_log)
                break
            index += 1
            t = time.perf_counter()
            # A repetition that runs on far past the end (held long, a slow stop) is ended.
            self.hard_end_ns = self.end_ns + int(max(60.0, 2 * last_wall_s) * 1e9)
            # Cleared before each repetition, not only after: the DSP idling through a floor
            # block can fault too (its board watchdog when a stall outlasts it), and the
            # next repetition's RUN would be refused (8 of 150 in a soak at load 13-16).
            self._clear_fault(between=True)
            self._repetition(index, dsp)
            last_wall_s = time.perf_counter() - t
            if not dsp.running():
                return "the DSP process ended during the soak"
            self._clear_fault()
            gc.collect()                    # the repetition's cycles freed before its sample
            self._spill_repetition(self.aggregate.sample_at_rest(now_ns()))
            if s.floor_share > 0 and not self._stop:
                share = s.floor_share / (1.0 - s.floor_share)
                block = min(_MAX_FLOOR_S, max(_MIN_FLOOR_S, share * last_wall_s))
                self._floor(min(block, (self.end_ns - now_ns()) * 1e-9), floor_log)
            self.aggregate.poll(now_ns())
        return "stopped on request" if self._stop else "done"

    def _repetition(self, index: int, dsp: DspProcess) -> None:
        config, s, a = self.config, self.settings, self.aggregate
        host = PcHost(config, self.trajectory, open_publisher=Publisher.opener(
            config, s.telemetry), log=self.log)
        runlog = None
        if s.log == "full":
            runlog = RunLog(self.folder / "repetitions" / f"{index:04d}", config)
        host.sink = Tee(a, runlog, _Watch(self, host))
        self._host, self._phase = host, f"repetition {index}"
        a.begin_repetition(index, host.report.phases)
        t0, started = now_ns(), time.time()
        rep, outcome, code = None, "", 1
        try:
            rep = host.run_checked()
            outcome, code = rep.outcome, rep.exit_code
        except SpmError as exc:           # a timeout, a refusal: this repetition failed
            outcome = f"{type(exc).__name__}: {exc}"
        finally:
            self._host = None
            r = host.report
            if runlog is not None:
                runlog.close(run_meta(config, self.trajectory, mode="realtime",
                                      plant=s.plant, step=False, duration_s=None,
                                      outcome=outcome, exit_code=code, host=r,
                                      started=started))
            self._unspilled = a.end_repetition({
                "start_s": (t0 - self.t0_ns) * 1e-9, "wall_s": (now_ns() - t0) * 1e-9,
                "outcome": outcome, "exit_code": code, "state": r.state,
                "faults": list(r.faults), "pc_cycle_ns": r.cycle_ns,
                "pc_model_age_ticks": r.model_age_ticks, "pc_cpu_share": r.cpu_share,
                "telemetry_read": r.telemetry_read, "telemetry_lost": r.telemetry_lost,
                "stopped": self._stop or now_ns() >= self.hard_end_ns})
            self.log(f"repetition {index}: {outcome}")

    def _spill_repetition(self, rest: dict | None = None) -> None:
        """The last repetition's record to its file, with its ``rest`` sample if given."""
        rec, self._unspilled = self._unspilled, None
        if rec is not None:
            self.reps.append({**rec, "rest": rest or None})

    def _clear_fault(self, between: bool = False) -> None:
        """A DSP left in FAULT is cleared with STOP (FAULT -> IDLE), as a PC that finds it
        so does. After a repetition the fault was recorded with it; ``between`` (before
        the next one) it is recorded in ``faults_between``."""
        host = PcHost(self.config, self.trajectory)
        try:
            host.attach()
            if host.dpram.peer_state() == ServoState.FAULT:
                if between:
                    self.log(f"the DSP was found in FAULT after the {self._phase}: "
                             "cleared with STOP")
                    self.faults_between.append({"after": self._phase,
                                                "at_s": (now_ns() - self.t0_ns) * 1e-9})
                host.command(Command.STOP)
        except SpmError as exc:
            self.log(f"clearing the DSP's FAULT failed: {exc}")
        finally:
            if host.dpram is not None:
                host.dpram.close()

    def _floor(self, seconds: float, floor_log) -> None:
        if seconds < _MIN_FLOOR_S:
            return
        self._phase = "floor"
        self.report_progress()
        t0 = now_ns()
        block = run_block(seconds, self.config.dsp.period_ns, self.realtime,
                          self.settings.cyclictest)
        if block.row is not None:
            floor_log.write(block.row, (t0 - self.t0_ns) * 1e-9, (now_ns() - self.t0_ns) * 1e-9)
        self.floor_row = merge_block(block, self.floor_row)    # the fixed footprint
        self.floors.append(block.as_dict())
        self.floor_s += block.seconds
        self.aggregate.poll(now_ns())
        self.report_progress()


def default_cyclictest() -> str | None:
    """cyclictest where installed (rt-tests), else None (the bare loop)."""
    return tool_available()
