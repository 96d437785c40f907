"""Records of a soak that come one a repetition or a floor block, kept on disk, not in memory.

A soak of any length keeps a fixed footprint (docs/soak.md, "Resources"): each repetition's
record (~2 kB as a Python dict) and each floor block's (~0.5 kB) would otherwise grow the
soak process by a few MB an hour with short repetitions - the very growth the soak is there
to find. ``RecordSpill`` appends each record to a JSON-lines file as it comes (flushed: a
soak killed mid-way leaves every record written so far) and reads them back once, for the
summary at the end.
"""

from __future__ import annotations

import json
from pathlib import Path

from pc_host.runlog import json_safe


class RecordSpill:
    """Dicts appended to ``path`` (JSON lines, plain values: ``json_safe``, so NaN reads
    back as None); ``count`` records so far; ``read()`` all of them, in order."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self.count = 0
        self._file = None

    def append(self, record: dict) -> None:
        if self._file is None:
            self._file = open(self.path, "a", encoding="utf-8")  # noqa: SIM115 - kept open
        line = json.dumps(json_safe(record, self.path.stem), allow_nan=False)
        self._file.write(line + "\n")
        self._file.flush()
        self.count += 1

    def read(self) -> list[dict]:
        if self._file is not None:
            self._file.flush()
        if not self.path.exists():
            return []
        with open(self.path, encoding="utf-8") as f:
            return [json.loads(line) for line in f if line.strip()]

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None
