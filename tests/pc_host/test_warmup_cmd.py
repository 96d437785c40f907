"""``spm warm-up``: every kernel into numba's cache ahead; its exit code says whether they are."""

from __future__ import annotations

import os

import shared.numba_cache
from pc_host.cli import main
from pc_host.run import _warm


def test_warm_up_exits_0_when_every_kernel_is_cached(capsys):
    assert main(["warm-up"]) == 0
    assert "every kernel is in numba's cache" in capsys.readouterr().err
    assert not _warm.running()                     # nothing of it left running


def test_warm_up_exits_1_naming_a_kernel_still_not_cached(monkeypatch, capsys):
    real = shared.numba_cache.is_cached
    monkeypatch.setattr(shared.numba_cache, "is_cached",
                        lambda rel, functions=(): rel != "hal/_kernels.py"
                        and real(rel, functions))
    monkeypatch.setattr(_warm, "start", lambda command: None)   # no compile to start
    assert main(["warm-up"]) == 1
    err = capsys.readouterr().err
    assert "hal/_kernels.py" in err and "dsp_node/_kernels.py" not in err


def test_the_dsp_compile_starts_only_for_commands_that_load_its_kernels(monkeypatch):
    started = []
    monkeypatch.setattr(_warm, "needed", lambda: True)
    monkeypatch.setattr(_warm.subprocess, "Popen", lambda argv, **kw: started.append(argv))
    for command in ("check", "ik", "pc", "monitor", "config", None):
        _warm.start(command)
    assert started == []
    try:
        _warm.start("run")
        assert len(started) == 1 and started[0][1:4] == ["-m", "dsp_node", "--warm-up"]
        at = started[0].index("--launcher-pid")
        assert started[0][at + 1] == str(os.getpid())
    finally:
        _warm._child = None


def test_the_index_of_a_kernel_since_removed_does_not_read_as_not_cached():
    """numba never deletes an index: a kernel moved to another module (hal's loopback kernels
    did) leaves one behind, which must not make the module read as never cached."""
    assert main(["warm-up"]) == 0
    rel = "hal/_kernels.py"
    where = shared.numba_cache._cache_dir(shared.numba_cache._ROOT / rel)
    stale = where / "_kernels.a_kernel_moved_away-1.py311.nbi"
    stale.write_bytes(b"not an index")     # read, it would say "not cached"
    try:
        assert shared.numba_cache.is_cached(rel)
    finally:
        stale.unlink()
