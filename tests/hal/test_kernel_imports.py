"""hal's kernels at the bottom: the device logic's kernel module imports none of its users,
the loopback's simulated hardware is a kernel module of its own, and no kernel module of hal
reaches a wrapper (the import graph read as shared.numba_cache reads it for the cache keys)."""

from __future__ import annotations

from pathlib import Path

from shared import numba_cache
from tests.import_graph import closure

REPO = Path(__file__).resolve().parents[2]
_HAL_KERNELS = REPO / "hal" / "_kernels.py"


def _users(target: Path) -> set[Path]:
    """The project modules (tests and scripts too) that import ``target`` themselves."""
    return {p for folder in ("shared", "hal", "dsp_node", "pc_host", "tests", "scripts")
            for p in (REPO / folder).rglob("*.py")
            if target in numba_cache.imported_sources(p)}


def _rel(paths) -> set[str]:
    return {p.relative_to(REPO).as_posix() for p in paths}


def test_hal_kernels_import_none_of_their_users():
    users = _users(_HAL_KERNELS)
    assert {"hal/_scaling.py", "dsp_node/_process.py"} <= _rel(users), "the reader is broken"
    imported = closure(_HAL_KERNELS)
    assert not users & imported, _rel(users & imported)
    # Below it only the declarations it compiles in (and the guard that stamps it).
    assert _rel(imported) == {"hal/_port.py", "hal/_types.py", "shared/records.py",
                              "shared/numba_cache.py"}


def test_the_loopback_hardware_is_its_own_kernel_module():
    loopback = REPO / "hal" / "_loopback_kernels.py"
    assert "loopback" not in _HAL_KERNELS.read_text().split('"""', 2)[2]
    assert _HAL_KERNELS not in closure(loopback)       # it needs none of the device logic
    assert REPO / "hal" / "loopback_hardware.py" in _users(loopback)
    assert not _users(loopback) & closure(loopback)


def test_no_hal_kernel_source_reaches_a_module_that_calls_kernels():
    kernels = {REPO / "hal" / "_kernels.py", REPO / "hal" / "_loopback_kernels.py"}
    callers = set().union(*(_users(k) for k in kernels))
    for source in numba_cache.kernel_paths():
        if source.parent.name == "hal":
            assert not callers & (closure(source) | {source}), source.name
