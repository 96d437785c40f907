"""``spm run``'s sequence: both processes in real time, the run folder, the report.

Check the trajectory (nothing starts if it fails) -> the run folder and its config.toml ->
the DSP child from that very file (so both sides run one configuration) -> the PC host in
this process (approach, trajectory, stop at rest, disarm) with the run log and the dashboard
on its telemetry -> the DSP stopped (SIGINT, its controlled stop) -> run.json, report.json,
figures. A stop request at any point (``request_stop``, from SIGINT/SIGTERM/SIGHUP) ends at
rest and still writes what was recorded; the DSP is stopped and its segment gone whatever
happens. A run that never moved (stopped before the DSP was ready, or the DSP refused to
start: a second instance, a board that would not home) keeps no run folder: there is
nothing to report, and an empty folder would read as a run (``RunResult.folder`` is then
None and ``outcome`` says why).
"""

from __future__ import annotations

import shutil
import time
from dataclasses import dataclass
from pathlib import Path

from pc_host.host import PcHost, Publisher
from pc_host.report import NothingToReport
from pc_host.run._dsp_process import DspProcess
from pc_host.run._meta import run_meta
from pc_host.run._tee import Tee
from pc_host.runlog import CONFIG_FILE, RunLog
from shared.realtime import RealtimeOptions


@dataclass
class RunResult:
    """What a run (real time or lock-step) left: its folder, exit code (0: completed without
    a fault), outcome in words, the report (None if it could not be written: ``report_error``
    says why; or if there was nothing to report, a run stopped before any motion:
    ``no_report`` says so). The PC's own RunReport is in run.json (``pc``, ``timing``)."""

    folder: Path | None
    exit_code: int
    outcome: str
    report: dict | None = None
    report_error: str = ""
    no_report: str = ""

    def add_report(self, write_report) -> RunResult:
        """``write_report(folder)`` into ``report``, or why it failed into ``report_error``
        (the run's data is on disk: say so, do not lose it); nothing if it is None."""
        if write_report is not None and self.folder is not None:
            try:
                self.report = write_report(self.folder)
            except NothingToReport as exc:
                self.no_report = str(exc)
            except Exception as exc:
                self.report_error = f"{type(exc).__name__}: {exc}"
        return self


class RealtimeRun:
    """One ``spm run``. ``run()`` returns a RunResult; ``request_stop()`` is safe from a
    signal handler at any moment (before the DSP is ready it skips the motion)."""

    def __init__(self, config, trajectory, folder: Path, *, plant: str = "default",
                 step: bool = False, duration_s: float | None = None, telemetry: bool = True,
                 sink=None, log=None, ready_timeout_s: float = 180.0,
                 write_report=None, realtime: RealtimeOptions | None = None):
        self.config, self.trajectory, self.folder = config, trajectory, Path(folder)
        self.plant, self.step, self.duration_s = plant, step, duration_s
        self.sink, self.log = sink, log or (lambda msg: None)
        self.ready_timeout_s = ready_timeout_s
        self.write_report = write_report
        self.realtime = realtime or RealtimeOptions()     # the DSP's real-time settings
        self.runlog: RunLog | None = None
        self.host = PcHost(config, trajectory, step=step, duration_s=duration_s,
                           open_publisher=Publisher.opener(config, telemetry), log=self.log)
        self.dsp: DspProcess | None = None
        self._stop = False

    def request_stop(self) -> None:
        self._stop = True
        self.host.request_stop()

    def run(self) -> RunResult:
        self.host.check()                      # Infeasible: nothing created, nothing started
        made = not self.folder.exists()
        self.runlog = RunLog(self.folder, self.config)
        self.host.sink = Tee(self.runlog, self.sink)
        config_file = self.folder / CONFIG_FILE        # written by RunLog: the DSP loads it
        self.dsp = DspProcess(config_file, self.folder / "dsp.log", self.config.dpram,
                              timing_file=self.folder / "dsp_timing.json",
                              realtime=self.realtime)
        started = time.time()
        rep, outcome, code = None, "", 1
        moved = False
        try:
            if not self._stop:
                self.log(f"starting the DSP process (log: {self.dsp.log_file})")
                if self.dsp.start(self.ready_timeout_s, lambda: self._stop):
                    self.log(f"DSP ready (pid {self.dsp.pid})")
            if self._stop:
                outcome = "stopped on request before the motion"
            else:
                moved = True
                rep = self.host.run_checked()
                outcome, code = rep.outcome, rep.exit_code
        except BaseException as exc:
            outcome = f"{type(exc).__name__}: {exc}"
            raise
        finally:
            dsp_code = self.dsp.stop()
            if dsp_code not in (0, None) and not (self._stop and not moved):
                code = 1
                outcome += f"; the DSP process exited with code {dsp_code}"
            if self._stop and code == 0:
                code = 1                       # stopped early: not a completed run
            self.runlog.close(run_meta(
                self.config, self.trajectory, mode="realtime", plant=self.plant,
                step=self.step, duration_s=self.duration_s, outcome=outcome, exit_code=code,
                host=rep if rep is not None else self.host.report, started=started,
                dsp_log=self.dsp.log_text(), dsp_timing=self.dsp.timing()))
            if not moved and made:
                shutil.rmtree(self.folder, ignore_errors=True)
        if not moved:
            return RunResult(None, code, outcome + "; nothing was recorded: no run folder "
                             "kept")
        return RunResult(self.folder, code, outcome).add_report(self.write_report)
