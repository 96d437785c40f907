"""``spm sim``'s sequence: the lock-step harness (pc_host.lockstep) into a run folder.

The same check, run folder, run log, run.json and report as ``spm run``; one process on a
virtual clock; ``progress(done_ticks, total_ticks)`` (spm sim's bar on a terminal) as the
harness calls it. A stop request ends the harness at the next progress call; what was
recorded is still written.
"""

from __future__ import annotations

import time
from pathlib import Path

from pc_host.run import _warm
from pc_host.run._meta import run_meta
from pc_host.run._realtime import RunResult
from pc_host.runlog import RunLog


class StopRequested(Exception):
    """Raised from the progress callback to end the harness early."""


class LockstepRun:
    """One ``spm sim``. ``run()`` returns a RunResult without its report (the caller's
    ``add_report``); ``request_stop()`` is safe from a signal handler."""

    def __init__(self, config, trajectory, folder: Path, *, plant: str = "default",
                 step: bool = False, duration_s: float | None = None, progress=None):
        self.config, self.trajectory, self.folder = config, trajectory, Path(folder)
        self.plant, self.step, self.duration_s = plant, step, duration_s
        self.progress = progress
        self._stop = False

    def request_stop(self) -> None:
        self._stop = True

    def run(self) -> RunResult:
        _warm.wait()         # the DSP's kernels, compiling beside the PC's: then loaded
        from pc_host.lockstep import check_lockstep, run_lockstep

        check_lockstep(self.config, self.trajectory)    # refused: no run folder
        runlog = RunLog(self.folder, self.config)
        started = time.time()
        result, outcome, code = None, "", 1

        def progress(done: int, total: int) -> None:
            if self.progress is not None:
                self.progress(done, total)
            if self._stop:
                raise StopRequested
        try:
            result = run_lockstep(self.config, self.trajectory, step=self.step,
                                  duration_s=self.duration_s, sink=runlog,
                                  progress=progress, checked=True)
            outcome, code = result.outcome, result.exit_code
        except StopRequested:
            outcome = "stopped on request"
        except BaseException as exc:
            outcome = f"{type(exc).__name__}: {exc}"
            raise
        finally:
            runlog.close(run_meta(
                self.config, self.trajectory, mode="lockstep", plant=self.plant,
                step=self.step, duration_s=self.duration_s, outcome=outcome,
                exit_code=code, host=result, started=started))
        return RunResult(self.folder, code, outcome)
