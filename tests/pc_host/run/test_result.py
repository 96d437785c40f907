"""RunResult.add_report: the report of a run, or why it could not be written."""

from __future__ import annotations

from pathlib import Path

from pc_host.report import NothingToReport
from pc_host.run import RunResult


def test_a_report_that_cannot_be_written_is_named_not_raised():
    def broken(folder):
        raise OSError(f"{folder}: disk full")

    result = RunResult(Path("r"), 0, "done").add_report(broken)
    assert result.report is None and result.report_error == "OSError: r: disk full"


def test_a_written_report_is_kept_and_none_writes_nothing():
    result = RunResult(Path("r"), 0, "done").add_report(lambda folder: {"folder": str(folder)})
    assert result.report == {"folder": "r"} and result.report_error == ""
    assert RunResult(Path("r"), 1, "x").add_report(None).report is None


def test_a_run_with_nothing_to_report_says_so_apart_from_a_failure():
    def nothing(folder):
        raise NothingToReport(f"no report: the run stopped before any motion; {folder} ...")

    result = RunResult(Path("r"), 1, "stopped").add_report(nothing)
    assert result.report is None and result.report_error == ""
    assert result.no_report == "no report: the run stopped before any motion; r ..."
