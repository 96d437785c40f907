"""JSON files of a run folder: plain values only, written under their name when complete."""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from shared.files import write_text_atomically


def json_safe(value, key: str = "value"):
    """``value`` as plain JSON types: numpy scalars and arrays as numbers and lists, tuples as
    lists, paths as strings, NaN and infinities as None (JSON has none). TypeError naming the
    key path for anything else."""
    if isinstance(value, Mapping):
        return {str(k): json_safe(v, f"{key}.{k}") for k, v in value.items()}
    if isinstance(value, np.ndarray):
        return json_safe(value.tolist(), key)
    if isinstance(value, (list, tuple)):
        return [json_safe(v, f"{key}[{i}]") for i, v in enumerate(value)]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if value is None or isinstance(value, (bool, int, str)):
        return value
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    raise TypeError(f"{key}: found a {type(value).__name__} ({value!r:.60}), expected numbers, "
                    "strings, lists or dicts of them")


def write_json(path: Path, value) -> None:
    """``value`` (made ``json_safe``) as indented JSON at ``path``, replaced atomically."""
    text = json.dumps(json_safe(value, path.stem), indent=2, allow_nan=False) + "\n"
    write_text_atomically(path, text)
