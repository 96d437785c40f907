"""The soak folder (docs/soak.md): soak.json, report.md with its figures, the worst stalls'
rows (worst_ticks.npy, decimated log), beside what the run wrote as it went (config.toml,
dsp.log, dsp_timing.json, the HdrHistogram logs, repetitions/ with --log full)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pc_host.runlog import write_json
from pc_host.soak._report import write_markdown
from pc_host.soak._summary import soak_summary

SOAK_FILE = "soak.json"
WORST_FILE = "worst_ticks.npy"


def write_soak(folder: Path, *, aggregate, **facts) -> dict:
    """Write the folder's summary files; soak.json's dict (with ``files``)."""
    summary = soak_summary(aggregate=aggregate, **facts)
    files = [SOAK_FILE]
    if aggregate is not None and len(aggregate.worst_event):
        events, rows = aggregate.worst_rows()
        np.save(folder / WORST_FILE, rows)
        summary["worst_ticks"] = {"file": WORST_FILE, "events": events.tolist(),
                                  "context_rows": aggregate.context,
                                  "shape": list(rows.shape)}
        files.append(WORST_FILE)
    try:
        files += write_markdown(folder, summary, aggregate, facts.get("floor_row"))
    except Exception as exc:        # the figures are a view: soak.json must still be there
        summary["report_error"] = f"{type(exc).__name__}: {exc}"
    summary["files"] = sorted(files + [p.name for p in folder.glob("*.hlog")])
    write_json(folder / SOAK_FILE, summary)
    return summary
