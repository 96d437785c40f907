"""Reading a run folder back: ``load_run(folder) -> Run``, and flat columns for pandas."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pc_host.runlog._runlog import CONFIG_FILE, DYNAMICS_FILE, RUN_FILE, TELEMETRY_FILE
from shared.config import Config, load_config
from shared.errors import SpmError
from shared.names import POSE_AXES
from shared.records import DYNAMICS, TELEMETRY

# Files larger than this are memory-mapped (read-only) instead of read: a soak run of hours
# is gigabytes, and a report reads each field once, a chunk of rows at a time (row_chunks
# releases the pages it read). 1 MiB: at 64 MiB a minute's log (69 MB) was read whole, the
# report's peak 316 MiB against 252 MiB for 5 minutes mapped.
MMAP_BYTES = 2**20


class RunFolderError(SpmError, ValueError):
    """A folder that is not a readable run: a file missing, unreadable or of another layout."""


@dataclass(frozen=True, eq=False)
class Run:
    """One run as logged: ``telemetry`` (n,) TELEMETRY and ``dynamics`` (m,) DYNAMICS rows
    (read-only memory maps when large), ``meta`` (run.json: the caller's facts and ``log``),
    ``config`` (config.toml, loaded), ``folder``."""

    folder: Path
    telemetry: np.ndarray
    dynamics: np.ndarray
    meta: dict
    config: Config

    @property
    def complete(self) -> bool:
        """Whether the log was closed (False: the run crashed or is still being written)."""
        return bool(self.meta.get("log", {}).get("complete", False))


def _records(path: Path, dtype: np.dtype) -> np.ndarray:
    if not path.is_file():
        raise RunFolderError(f"run folder {path.parent}: {path.name}: found no such file, "
                             "expected the run's log (written by RunLog)")
    mmap = "r" if path.stat().st_size > MMAP_BYTES else None
    try:
        rows = np.load(path, mmap_mode=mmap, allow_pickle=False)
    except (ValueError, OSError, EOFError) as exc:
        raise RunFolderError(f"{path}: found an unreadable file ({exc}), expected a NumPy "
                             ".npy file") from None
    if rows.dtype != dtype or rows.ndim != 1:
        raise RunFolderError(f"{path}: found rows of another layout (shape {rows.shape}, "
                             f"{len(rows.dtype.names or ())} fields), expected (n,) rows of "
                             "this version's shared.records (see run.json's "
                             "log.records_layout_version)")
    return rows


def load_run(folder: str | Path) -> Run:
    """The run logged in ``folder``; RunFolderError naming the file that is missing or bad
    (ConfigError for a config.toml that no longer loads)."""
    folder = Path(folder)
    if not folder.is_dir():
        raise RunFolderError(f"run folder {folder}: found no such folder, expected a run's "
                             "folder (telemetry.npy, dynamics.npy, run.json, config.toml)")
    try:
        meta = json.loads((folder / RUN_FILE).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise RunFolderError(f"run folder {folder}: {RUN_FILE}: found no such file, expected "
                             "the run's description") from None
    except (ValueError, OSError) as exc:
        raise RunFolderError(f"{folder / RUN_FILE}: found unreadable JSON ({exc})") from None
    if not (folder / CONFIG_FILE).is_file():
        raise RunFolderError(f"run folder {folder}: {CONFIG_FILE}: found no such file, "
                             "expected the configuration the run used")
    return Run(folder=folder, telemetry=_records(folder / TELEMETRY_FILE, TELEMETRY),
               dynamics=_records(folder / DYNAMICS_FILE, DYNAMICS), meta=meta,
               config=load_config(folder / CONFIG_FILE))


def _labels(name: str, shape: tuple) -> list[str]:
    """Column suffixes of one array field: pose axes for poses, legs 1..6 otherwise."""
    if not shape:
        return [""]
    if "pose" in name and shape == (len(POSE_AXES),):
        return [f".{a}" for a in POSE_AXES]
    return ["." + ".".join(str(i + 1) for i in index) for index in np.ndindex(*shape)]


def flat_columns(rows: np.ndarray, prefix: str = "") -> dict[str, np.ndarray]:
    """One 1-d column per scalar of the records ``rows`` (n,), named by their path:
    ``feedback.l_m.1`` .. ``.6`` (legs as users number them), ``true_pose_m_rad.x`` ..
    ``.gamma``, ``m_kg.1.2`` (row, column). Views, not copies: ``pandas.DataFrame(
    flat_columns(np.load("telemetry.npy")))`` is the table."""
    out: dict[str, np.ndarray] = {}
    for name in rows.dtype.names:
        sub, _ = rows.dtype.fields[name][:2]
        column = rows[name]
        if sub.names:
            out.update(flat_columns(column, f"{prefix}{name}."))
            continue
        for suffix, index in zip(_labels(name, sub.shape), np.ndindex(*sub.shape)):
            out[f"{prefix}{name}{suffix}"] = column[(slice(None), *index)]
    return out
