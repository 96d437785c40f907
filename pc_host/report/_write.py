"""``write_report(folder)``: a logged run's report.json and figures, beside its log."""

from __future__ import annotations

from pathlib import Path

from pc_host.report._figures import draw_figures
from pc_host.report._report import motion_ticks, report_pass
from pc_host.runlog import REPORT_CHUNK_ROWS, Run, load_run, write_json
from shared.errors import SpmError

REPORT_FILE = "report.json"


class NothingToReport(SpmError):
    """A run stopped before any motion: no report is written (its figures would all be
    empty); the folder keeps its log up to the stop and run.json its outcome."""


def write_figures(run: Run, report: dict, folder: str | Path,
                  chunk_rows: int = REPORT_CHUNK_ROWS) -> list[Path]:
    """The figures of ``run`` (whose report is ``report``) into ``folder``: the paths, in
    ``FIGURES``'s order. A pass over the run of its own: ``write_report`` shares one."""
    _, series, timing = report_pass(run, figures=True, chunk_rows=chunk_rows)
    return draw_figures(run, report, series, timing, folder)


def write_report(folder: str | Path, figures: bool = True,
                 chunk_rows: int = REPORT_CHUNK_ROWS) -> dict:
    """Load the run in ``folder``, compute its report, write report.json (and the figures,
    unless ``figures`` is False) there; the report, with ``figures`` (file names) in it.
    NothingToReport (nothing written) for a run that logged no tick of any phase."""
    folder = Path(folder)
    run = load_run(folder)
    if not motion_ticks(run, chunk_rows):
        raise NothingToReport(
            f"no report: the run stopped before any motion ({len(run.telemetry)} ticks "
            f"logged, none of a phase); {folder} keeps the log up to the stop and run.json "
            "its outcome")
    report, series, timing = report_pass(run, figures=figures, chunk_rows=chunk_rows)
    report["figures"] = ([p.name for p in draw_figures(run, report, series, timing, folder)]
                         if figures else [])
    write_json(folder / REPORT_FILE, report)
    return report
