"""The stale-cache guard: one list of kernel sources, keyed on their content, and a caller
that runs the new code after an edit of a kernel in another module."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from numba.core import caching
from numba.core.dispatcher import Dispatcher

from shared import numba_cache

REPO = Path(__file__).resolve().parents[2]


def test_the_list_holds_every_module_with_cached_kernels():
    cached = set()
    for folder in ("shared", "pc_host", "hal", "dsp_node"):
        for path in (REPO / folder).rglob("*.py"):
            if "cache=True" in path.read_text():
                cached.add(path.relative_to(REPO).as_posix())
    assert cached, "no cached kernels found: the walk is broken"
    assert cached <= set(numba_cache.KERNEL_SOURCES)
    assert all(p.is_file() for p in numba_cache.kernel_paths())


def test_every_cached_kernel_is_stamped_by_the_guard():
    import importlib

    stamped = 0
    for rel in numba_cache.KERNEL_SOURCES:   # each imported here: run alone, none is yet
        module = importlib.import_module(rel[:-3].replace("/", "."))
        for name, obj in vars(module).items():
            if isinstance(obj, Dispatcher) and obj.__module__ == module.__name__:
                locator = obj._cache._impl.locator  # numba's own, private: fails loudly
                assert isinstance(locator, numba_cache.KernelSetLocator), f"{rel}: {name}"
                stamped += 1
    assert stamped >= 30


def test_the_digest_follows_the_content_not_the_timestamp(tmp_path):
    a, b = tmp_path / "a.py", tmp_path / "b.py"
    a.write_text("x = 1\n")
    b.write_text("y = 2\n")
    first = numba_cache.sources_digest([a, b])
    os.utime(a, ns=(10**18, 10**18))  # newer timestamp, same content
    assert numba_cache.sources_digest([a, b]) == first
    b.write_text("y = 3\n")
    os.utime(b, ns=(2 * 10**18, 2 * 10**18))
    assert numba_cache.sources_digest([a, b]) != first


def test_the_locator_stands_first_and_keeps_numbas_cache_location():
    import shared.dynamics._assemble as asm

    numba_cache.install()
    numba_cache.install()
    classes = caching.CacheImpl._locator_classes
    assert classes[0] is numba_cache.KernelSetLocator
    assert classes.count(numba_cache.KernelSetLocator) == 1
    py_func = asm.mvg_into.py_func
    ours = numba_cache.KernelSetLocator.from_function(py_func, asm.__file__)
    theirs = next(loc for cls in classes[1:]
                  if (loc := cls.from_function(py_func, asm.__file__)) is not None)
    assert ours.get_cache_path() == theirs.get_cache_path()
    assert ours.get_source_stamp() == ("kernel-set-sha256", numba_cache.sources_digest())
    # A module outside the list is numba's business alone.
    assert numba_cache.KernelSetLocator.from_function(py_func, __file__) is None


_PROBE = """
import numpy as np
from shared.dynamics import DynamicsModel
from shared.config import load_config
m, v, g = DynamicsModel(load_config().machine).mvg(np.zeros(6), np.zeros(6))
print(repr(g.tolist()))
"""


@pytest.mark.slow
def test_an_edited_kinematics_kernel_reaches_the_dynamics_through_numba_cache_dir(tmp_path):
    # A copy of the packages with its own NUMBA_CACHE_DIR: run, edit legs_into (called by the
    # dynamics' kernels from another module), run again from the warm cache.
    for folder in ("shared", "pc_host"):
        shutil.copytree(REPO / folder, tmp_path / folder,
                        ignore=shutil.ignore_patterns("__pycache__"))
    env = {**os.environ, "PYTHONPATH": str(tmp_path), "NUMBA_CACHE_DIR": str(tmp_path / "nc")}

    def probe():
        done = subprocess.run([sys.executable, "-c", _PROBE], cwd=tmp_path, env=env,
                              capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, done.stderr
        return np.array(eval(done.stdout))

    before = probe()
    assert any((tmp_path / "nc").rglob("*.nbi")), "nothing was cached"
    kernels = tmp_path / "shared" / "kinematics" / "kernels.py"
    source = kernels.read_text()
    assert source.count("lk += geo.z0_m\n") == 1
    kernels.write_text(source.replace("lk += geo.z0_m\n", "lk += geo.z0_m + 0.01\n"))
    after = probe()
    # The edit raises every leg's base point by 1 cm: the old machine code would print the
    # same G again; the new one prints G of the pose 1 cm higher.
    from shared.config import load_config
    from shared.dynamics import DynamicsModel

    _, _, expected = DynamicsModel(load_config().machine).mvg(np.array([0, 0, 0.01, 0, 0, 0]),
                                                              np.zeros(6))
    assert not np.array_equal(after, before)
    np.testing.assert_allclose(after, expected, rtol=1e-12, atol=0)
