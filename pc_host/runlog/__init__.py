"""The run folder: a run's full-rate log, its config and its description (docs/run-folder.md).

- ``RunLog(folder, config)``: the run-log sink (``telemetry(rows)``, ``dynamics(rows)``),
  streamed into ``telemetry.npy`` / ``dynamics.npy`` (NumPy files of the records' own
  dtypes, ``shared.records``), with ``config.toml``; ``close(meta)`` writes ``run.json``.
- ``load_run(folder) -> Run``: the rows (memory-mapped when large), meta and config back;
  ``row_chunks(rows)``: them a chunk at a time in bounded memory (a map's pages released);
  ``flat_columns(rows)``: one named 1-d column per scalar, for pandas.
- ``json_safe`` / ``write_json``: the folder's JSON (plain values, written atomically).
"""

from pc_host.runlog._chunks import REPORT_CHUNK_ROWS, row_chunks
from pc_host.runlog._json import json_safe, write_json
from pc_host.runlog._load import MMAP_BYTES, Run, RunFolderError, flat_columns, load_run
from pc_host.runlog._npy_stream import NpyStream
from pc_host.runlog._runlog import (
    CHUNK_ROWS,
    CONFIG_FILE,
    DYNAMICS_FILE,
    FOLDER_VERSION,
    RUN_FILE,
    TELEMETRY_FILE,
    RunFolderExists,
    RunLog,
)

__all__ = ["CHUNK_ROWS", "CONFIG_FILE", "DYNAMICS_FILE", "FOLDER_VERSION", "MMAP_BYTES",
           "REPORT_CHUNK_ROWS", "RUN_FILE", "TELEMETRY_FILE", "NpyStream", "Run",
           "RunFolderError", "RunFolderExists", "RunLog", "flat_columns", "json_safe",
           "load_run", "row_chunks", "write_json"]
