"""The project's import graph as shared.numba_cache reads it for the cache keys, walked here
for the tests of it (hal's kernels at the bottom, no cycles)."""

from __future__ import annotations

from pathlib import Path

from shared import numba_cache


def closure(path: Path) -> set[Path]:
    """Every project module ``path`` imports, transitively, lazy imports included (itself
    only through a cycle)."""
    seen, todo = set(), list(numba_cache.imported_sources(path))
    while todo:
        p = todo.pop()
        if p not in seen:
            seen.add(p)
            todo.extend(numba_cache.imported_sources(p))
    return seen
