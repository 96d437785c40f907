"""``write_report(folder)``: a logged run's report.json and figures, beside its log."""

from __future__ import annotations

from pathlib import Path

from pc_host.report._figures import write_figures
from pc_host.report._offline import recompute
from pc_host.report._report import compute_report, motion_ticks
from pc_host.runlog import load_run, write_json
from shared.errors import SpmError

REPORT_FILE = "report.json"


class NothingToReport(SpmError):
    """A run stopped before any motion: no report is written (its figures would all be
    empty); the folder keeps its log up to the stop and run.json its outcome."""


def write_report(folder: str | Path, figures: bool = True) -> dict:
    """Load the run in ``folder``, compute its report, write report.json (and the figures,
    unless ``figures`` is False) there; the report, with ``figures`` (file names) in it.
    NothingToReport (nothing written) for a run that logged no tick of any phase."""
    folder = Path(folder)
    run = load_run(folder)
    if not motion_ticks(run):
        raise NothingToReport(
            f"no report: the run stopped before any motion ({len(run.telemetry)} ticks "
            f"logged, none of a phase); {folder} keeps the log up to the stop and run.json "
            "its outcome")
    off = recompute(run.config, run.telemetry)
    report = compute_report(run, offline=off)
    report["figures"] = ([p.name for p in write_figures(run, report, folder, offline=off)]
                         if figures else [])
    write_json(folder / REPORT_FILE, report)
    return report
