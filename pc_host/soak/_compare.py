"""``spm soak --compare A B``: every number of two soak.json files side by side with B / A."""

from __future__ import annotations

import json
import math
from pathlib import Path

from shared.errors import SpmError

# Keys whose values are not figures of the soak (the per-interval and per-repetition lists
# differ in length between soaks; the summaries of them are compared instead).
_SKIP = ("series", "repetitions.list", "timing.events.list", "definitions", "worst_ticks",
         "files", "soak.design")


class SoakFolderError(SpmError, ValueError):
    """A folder without a readable soak.json."""


def load_summary(folder: str | Path) -> dict:
    path = Path(folder) / "soak.json"
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise SoakFolderError(f"{path}: found no such file, expected a soak folder (spm "
                              "soak --out)") from None
    except (OSError, ValueError) as exc:
        raise SoakFolderError(f"{path}: found unreadable JSON ({exc})") from None


def flatten(doc, prefix: str = "") -> dict[str, float]:
    """Every number of ``doc`` by its dotted path (lists by index; booleans as 0/1; the
    keys of ``_SKIP`` left out)."""
    out: dict[str, float] = {}
    if any(prefix == s or prefix.startswith(s + ".") for s in _SKIP):
        return out
    if isinstance(doc, dict):
        for k, v in doc.items():
            out.update(flatten(v, f"{prefix}.{k}" if prefix else str(k)))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            out.update(flatten(v, f"{prefix}[{i}]"))
    elif isinstance(doc, bool):
        out[prefix] = float(doc)
    elif isinstance(doc, (int, float)) and math.isfinite(doc):
        out[prefix] = float(doc)
    return out


def compare(a: str | Path, b: str | Path) -> list[tuple[str, float | None, float | None,
                                                        float | None]]:
    """(key, A, B, B / A) for every number in either soak.json, in A's order then B's."""
    fa, fb = flatten(load_summary(a)), flatten(load_summary(b))
    keys = list(fa) + [k for k in fb if k not in fa]
    rows = []
    for k in keys:
        x, y = fa.get(k), fb.get(k)
        ratio = y / x if x not in (None, 0.0) and y is not None else None
        rows.append((k, x, y, ratio))
    return rows


def compare_markdown(a, b, rows) -> str:
    def cell(v):
        return "-" if v is None else f"{v:.6g}"

    out = [f"# Soak comparison\n\nA: {a}\n\nB: {b}\n", "| figure | A | B | B / A |",
           "|---|---|---|---|"]
    out += [f"| {k} | {cell(x)} | {cell(y)} | {cell(r)} |" for k, x, y, r in rows]
    return "\n".join(out) + "\n"
