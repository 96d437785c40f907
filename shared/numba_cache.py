"""Guard against stale numba caches of kernels compiled across modules.

numba's on-disk cache (``cache=True``) is checked against the timestamp of the module that
holds the function only. A kernel that calls kernels of *another* module keeps its cached
machine code when that other module changes, and so silently runs the old code. Packages
whose kernels call across modules call :func:`drop_stale_caches` before importing them.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path


def drop_stale_caches(package_dir: Path, sources: Iterable[Path]) -> int:
    """Delete the package's numba cache files if any of ``sources`` is newer than one of them.

    ``package_dir`` is the folder of the compiled modules (its ``__pycache__`` holds the
    ``*.nbi``/``*.nbc`` files); ``sources`` are every file their kernels are compiled from.
    Returns how many files were deleted; a cache that cannot be read or deleted is left alone
    (numba then recompiles or uses it as before).
    """
    cache = Path(package_dir) / "__pycache__"
    try:
        entries = [p for p in cache.iterdir() if p.suffix in (".nbi", ".nbc")]
        if not entries:
            return 0
        oldest = min(p.stat().st_mtime for p in entries if p.suffix == ".nbi")
        newest = max(Path(s).stat().st_mtime for s in sources)
    except (OSError, ValueError):
        return 0
    if newest <= oldest:
        return 0
    deleted = 0
    for p in entries:
        try:
            p.unlink()
            deleted += 1
        except OSError:
            pass
    return deleted
