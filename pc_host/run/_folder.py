"""Where a run's files go: ``--out DIR``, or a fresh ``runs/<UTC time>-<trajectory>/``."""

from __future__ import annotations

import re
import time
from pathlib import Path

from shared.errors import ConfigError, Problem

DEFAULT_ROOT = Path("runs")
_UNSAFE = re.compile(r"[^A-Za-z0-9._-]+")


def run_folder(out: str | Path | None, trajectory_name: str,
               root: Path = DEFAULT_ROOT) -> Path:
    """The folder for a new run (not created). ``out``: the user's ``--out`` (refused if it
    names a file or a non-empty folder, so that no earlier run is overwritten); None: a new
    folder under ``root`` named by the UTC time and the trajectory, with a counter suffix if
    two runs start in the same second."""
    if out is not None:
        path = Path(out)
        if path.exists() and (not path.is_dir() or any(path.iterdir())):
            what = "a file" if not path.is_dir() else "a folder that is not empty"
            raise ConfigError([Problem("--out", str(path), "a new or empty folder "
                                       f"(found {what}: a run never overwrites another)")],
                              source="arguments")
        return path
    stem = time.strftime("%Y%m%d-%H%M%S", time.gmtime()) + "-" + \
        (_UNSAFE.sub("_", Path(trajectory_name).stem).strip("_") or "run")
    path, n = root / stem, 1
    while path.exists():
        n += 1
        path = root / f"{stem}-{n}"
    return path
