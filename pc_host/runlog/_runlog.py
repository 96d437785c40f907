"""The log of one run, streamed into its folder (docs/run-folder.md).

``RunLog(folder, config)`` is the run-log sink of the PC host, the lock-step harness and
``spm run``: ``telemetry(rows)`` and ``dynamics(rows)`` copy the rows into a buffer and
write them in chunks (``NpyStream``); ``close(meta)`` flushes, finishes the files and writes
``run.json``. The config is written as ``config.toml`` at once, and ``run.json`` twice: at
the start (``log.complete`` false) and at ``close`` - a run that crashed still has its
config, its start time and the rows of its last flush.
"""

from __future__ import annotations

import datetime
import time
from pathlib import Path

import numpy as np

from pc_host.runlog._json import json_safe, write_json
from pc_host.runlog._npy_stream import NpyStream
from shared.config import Config, config_to_toml
from shared.errors import SpmError
from shared.files import write_text_atomically
from shared.records import DYNAMICS, LAYOUT_VERSION, TELEMETRY
from shared.version import software_version

# The folder's own layout: which files, what run.json's "log" holds. Changes when they do.
FOLDER_VERSION = 1
TELEMETRY_FILE = "telemetry.npy"
DYNAMICS_FILE = "dynamics.npy"
RUN_FILE = "run.json"
CONFIG_FILE = "config.toml"
# Rows per write: about a second of ticks (640 kB of telemetry), so a write costs the caller
# well under a millisecond and a crash loses at most that second.
CHUNK_ROWS = 1024


class RunFolderExists(SpmError, FileExistsError):
    """The folder asked for already holds files: a run never writes over another."""


def _wall_time() -> dict:
    t = time.time()
    iso = datetime.datetime.fromtimestamp(t, datetime.UTC).isoformat(timespec="milliseconds")
    return {"unix_s": t, "utc": iso}


def _prepare(folder: Path) -> Path:
    if folder.exists():
        if not folder.is_dir():
            raise RunFolderExists(f"run folder {folder}: found a file, expected a new or empty "
                                  "folder")
        found = sorted(p.name for p in folder.iterdir())
        if found:
            shown = ", ".join(found[:5]) + (", ..." if len(found) > 5 else "")
            raise RunFolderExists(f"run folder {folder}: found {len(found)} entries ({shown}), "
                                  "expected a new or empty folder (a run never writes over "
                                  "another; pick a new --out)")
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def _rows(rows, dtype: np.dtype, what: str) -> np.ndarray:
    if not (isinstance(rows, np.ndarray) and rows.dtype == dtype and rows.ndim <= 1):
        raise TypeError(f"RunLog.{what}: found {getattr(rows, 'dtype', type(rows).__name__)!r} "
                        f"of shape {getattr(rows, 'shape', None)}, expected (n,) or one 0-d "
                        f"record of the {what.upper()} dtype (shared.records)")
    return rows


class RunLog:
    """The streamed log of one run in ``folder`` (created; refused if it holds anything).

    ``telemetry(rows)``: TELEMETRY rows (1-d) in tick order as drained; ``dynamics(rows)``:
    DYNAMICS rows (1-d, or one 0-d record), the models the PC computed in the order written.
    Both copy (the caller reuses its arrays) and raise only on a real I/O error (OSError) or
    rows of another dtype (TypeError, a wiring error met at the first call).
    ``close(meta)``: ``meta`` (the caller's facts: trajectory, mode, plant, phases, period_ns,
    outcome, exit_code, timing dicts; JSON-safe values, numpy ones converted) goes into
    run.json beside ``log`` (rows written, layout versions, start and end wall time,
    software version, complete), which is the log's own key.
    """

    def __init__(self, folder: str | Path, config: Config, chunk_rows: int = CHUNK_ROWS):
        self.folder = _prepare(Path(folder))
        write_text_atomically(self.folder / CONFIG_FILE, config_to_toml(config))
        self._log = {"folder_version": FOLDER_VERSION, "records_layout_version": LAYOUT_VERSION,
                     "software_version": software_version(), "start": _wall_time(),
                     "end": None, "complete": False, "rows": {"telemetry": 0, "dynamics": 0},
                     "period_ns": config.dsp.period_ns}
        write_json(self.folder / RUN_FILE, {"log": self._log})
        self._telemetry = NpyStream(self.folder / TELEMETRY_FILE, TELEMETRY, chunk_rows)
        self._dynamics = NpyStream(self.folder / DYNAMICS_FILE, DYNAMICS, chunk_rows)

    @property
    def closed(self) -> bool:
        return self._log["complete"]

    def telemetry(self, rows: np.ndarray) -> None:
        """Append TELEMETRY rows (copied)."""
        self._telemetry.append(_rows(rows, TELEMETRY, "telemetry"))

    def dynamics(self, rows: np.ndarray) -> None:
        """Append DYNAMICS rows or one record (copied)."""
        self._dynamics.append(_rows(rows, DYNAMICS, "dynamics"))

    def flush(self) -> None:
        """Write what is buffered now (the files load up to here after a crash)."""
        self._telemetry.flush()
        self._dynamics.flush()

    def close(self, meta: dict) -> None:
        """Flush, finish the files and write run.json with ``meta`` and ``log``.

        ValueError if ``meta`` has a ``log`` key; TypeError (naming the key) for a value
        that is not JSON-safe; RuntimeError if already closed. The files are finished
        before run.json is written, whatever ``meta`` holds.
        """
        if self.closed:
            raise RuntimeError(f"RunLog of {self.folder}: already closed")
        try:
            self._telemetry.close()
        finally:
            self._dynamics.close()
        if "log" in meta:
            raise ValueError("RunLog.close: meta: found a 'log' key, expected none (run.json's "
                             "'log' is the RunLog's own: rows, versions, wall times)")
        safe = json_safe(dict(meta), "meta")
        self._log.update(end=_wall_time(), complete=True,
                         rows={"telemetry": self._telemetry.rows,
                               "dynamics": self._dynamics.rows})
        write_json(self.folder / RUN_FILE, {**safe, "log": self._log})
