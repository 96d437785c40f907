"""The stale-cache guard of kernels compiled across modules."""

from __future__ import annotations

import os

from shared.numba_cache import drop_stale_caches


def _cache(tmp_path, mtime):
    cache = tmp_path / "__pycache__"
    cache.mkdir()
    for name in ("_k.f-10.py311.nbi", "_k.f-10.py311.1.nbc", "_k.pyc"):
        (cache / name).write_text("x")
        os.utime(cache / name, (mtime, mtime))
    return cache


def test_newer_source_drops_the_numba_files_only(tmp_path):
    cache = _cache(tmp_path, 1000.0)
    src = tmp_path / "dep.py"
    src.write_text("x")
    os.utime(src, (2000.0, 2000.0))
    assert drop_stale_caches(tmp_path, [src]) == 2
    assert sorted(p.name for p in cache.iterdir()) == ["_k.pyc"]


def test_older_source_keeps_the_cache(tmp_path):
    cache = _cache(tmp_path, 3000.0)
    src = tmp_path / "dep.py"
    src.write_text("x")
    os.utime(src, (2000.0, 2000.0))
    assert drop_stale_caches(tmp_path, [src]) == 0
    assert len(list(cache.iterdir())) == 3


def test_no_cache_folder(tmp_path):
    assert drop_stale_caches(tmp_path, [tmp_path / "missing.py"]) == 0
