"""The run report: pure functions over a logged run (``pc_host.runlog.Run``), in chunks of
rows (bounded memory for a run of any length).

- ``compute_report(run) -> dict``: the contents of report.json (docs/run-folder.md);
- ``write_figures(run, report, folder) -> list[Path]``: the paper's Figs. 3-6 and a timing
  histogram as PNG (matplotlib, Agg, imported only here);
- ``write_report(folder) -> dict``: load the run, compute, write report.json and figures
  (``NothingToReport`` for a run stopped before any motion: nothing written).
"""

from pc_host.report._figures import FIGURES
from pc_host.report._offline import Offline, recompute
from pc_host.report._report import REPORT_VERSION, compute_report
from pc_host.report._write import REPORT_FILE, NothingToReport, write_figures, write_report

__all__ = ["FIGURES", "REPORT_FILE", "REPORT_VERSION", "NothingToReport", "Offline",
           "compute_report", "recompute", "write_figures", "write_report"]
