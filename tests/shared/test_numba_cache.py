"""The stale-cache guard: one list of kernel sources, each kernel keyed on the contents of
the sources it depends on, and a caller that runs the new code after an edit of a kernel
in another module."""

from __future__ import annotations

import ast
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
from tests.import_graph import closure

REPO = Path(__file__).resolve().parents[2]


def _has_cached_kernels(path: Path) -> bool:
    """Whether ``path`` calls anything with ``cache=True`` (njit's, in code, not in prose)
    or defines an entry point (``numba_cache.entry``, cached); the guard that defines that
    decorator is none."""
    if path == REPO / "shared" / "numba_cache.py":
        return False
    return any((isinstance(node, ast.keyword) and node.arg == "cache"
                and isinstance(node.value, ast.Constant) and node.value.value is True)
               or (isinstance(node, ast.Attribute) and node.attr == "entry"
                   and isinstance(node.value, ast.Name) and node.value.id == "numba_cache")
               for node in ast.walk(ast.parse(path.read_text())))


def test_the_list_holds_every_module_with_cached_kernels():
    cached = set()
    for folder in ("shared", "pc_host", "hal", "dsp_node"):
        for path in (REPO / folder).rglob("*.py"):
            if _has_cached_kernels(path):
                cached.add(path.relative_to(REPO).as_posix())
    assert {"hal/_kernels.py", "hal/_loopback_kernels.py", "dsp_node/_kernels.py"} <= cached, \
        "the walk is broken"
    assert cached <= set(numba_cache.KERNEL_SOURCES)
    assert all(p.is_file() for p in numba_cache.kernel_paths())
    # The wrappers above the kernels and the guard itself compile into no kernel.
    for wrapper in ("hal/_scaling.py", "hal/loopback_hardware.py", "hal/_board.py",
                    "shared/numba_cache.py"):
        assert wrapper not in numba_cache.KERNEL_SOURCES, wrapper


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
    assert ours.get_source_stamp() == (numba_cache.STAMP_TAG,
                                       numba_cache.module_digest(asm.__file__).hex())
    # A module outside the list is numba's business alone.
    assert numba_cache.KernelSetLocator.from_function(py_func, __file__) is None


# What each kernel source's key covers: itself and the kernel sources it imports, transitively
# (written out here, not derived: the test of the reader that derives it).
_DEPENDS = {
    "shared/records.py": set(),
    "shared/servo_states.py": set(),
    "shared/_hdr_kernels.py": set(),
    "shared/kinematics/_tuples.py": set(),
    "shared/kinematics/kernels.py": {"shared/kinematics/_tuples.py"},
    "shared/dynamics/_params.py": {"shared/records.py"},    # through shared.config
    "shared/dpram/_kernels.py": set(),
    "dsp_node/_kernels.py": {"shared/records.py", "shared/servo_states.py",
                             "shared/dpram/_kernels.py"},
    "hal/_port.py": {"shared/records.py"},
    "hal/_types.py": {"shared/records.py"},
    "hal/_kernels.py": {"shared/records.py", "hal/_port.py", "hal/_types.py"},
    "hal/_watchdog.py": {"shared/records.py", "hal/_port.py"},
    "hal/_loopback_kernels.py": {"shared/records.py", "hal/_port.py", "hal/_watchdog.py"},
}
_KINEMATICS = {"shared/records.py", "shared/kinematics/kernels.py",
               "shared/kinematics/_tuples.py", "shared/dynamics/_params.py"}
_DEPENDS["shared/dynamics/_tuples.py"] = _KINEMATICS
_DEPENDS["shared/dynamics/_kernels.py"] = _KINEMATICS
_DEPENDS["shared/dynamics/_assemble.py"] = _KINEMATICS | {"shared/dynamics/_tuples.py",
                                                          "shared/dynamics/_kernels.py"}
_DEPENDS["shared/dynamics/_cycle_kernel.py"] = (_DEPENDS["shared/dynamics/_assemble.py"]
                                                | {"shared/dynamics/_assemble.py"})


def test_each_kernel_source_depends_on_what_it_imports():
    assert set(_DEPENDS) == set(numba_cache.KERNEL_SOURCES)
    for rel, expected in _DEPENDS.items():
        found = {p.relative_to(REPO).as_posix() for p in numba_cache.dependencies(REPO / rel)}
        assert found == expected | {rel}, rel


@pytest.fixture
def tree_copy(tmp_path, monkeypatch):
    """A copy of the packages the kernels live in, the guard's root pointed at it."""
    for folder in ("shared", "hal", "dsp_node"):
        shutil.copytree(REPO / folder, tmp_path / folder,
                        ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(numba_cache, "_ROOT", tmp_path)
    return tmp_path


def _stamps(root: Path) -> dict[str, tuple]:
    return {rel: numba_cache.source_stamp(root / rel) for rel in numba_cache.KERNEL_SOURCES}


def _edit(path: Path, text: str) -> None:
    stat = path.stat()
    path.write_text(path.read_text() + text)
    os.utime(path, ns=(stat.st_atime_ns, stat.st_mtime_ns + 10**9))   # a new (path, mtime)


@pytest.mark.parametrize("edited", sorted(_DEPENDS))
def test_an_edit_of_one_kernel_source_changes_the_keys_of_its_dependants_only(tree_copy,
                                                                            edited):
    before = _stamps(tree_copy)
    _edit(tree_copy / edited, "\n_EDITED = 1\n")
    after = _stamps(tree_copy)
    changed = {rel for rel in before if after[rel] != before[rel]}
    assert changed == {rel for rel, deps in _DEPENDS.items() if rel == edited or edited in deps}


@pytest.mark.parametrize("edited", ["hal/_scaling.py", "hal/loopback_hardware.py",
                                    "hal/_board.py", "hal/__init__.py", "shared/numba_cache.py",
                                    "shared/config/_machine.py", "shared/kinematics/__init__.py"])
def test_an_edit_of_a_module_that_is_no_kernel_source_changes_no_key(tree_copy, edited):
    # The wrappers that call the kernels, the guard, and modules a kernel source imports
    # only on the way to others (shared.config's types, a package's re-exports).
    before = _stamps(tree_copy)
    _edit(tree_copy / edited, '\n"""A docstring."""\n_EDITED = 1\n')
    assert _stamps(tree_copy) == before


def test_a_new_import_between_kernel_sources_enters_the_key(tree_copy):
    before = _stamps(tree_copy)
    _edit(tree_copy / "hal/_types.py", "\nfrom shared import (  # a parenthesised list\n"
          "    servo_states,\n)\n")
    after = _stamps(tree_copy)
    assert after["hal/_kernels.py"] != before["hal/_kernels.py"]
    assert [p.relative_to(tree_copy).as_posix() for p in
            numba_cache.dependencies(tree_copy / "hal/_kernels.py")] == [
        "shared/records.py", "shared/servo_states.py", "hal/_port.py", "hal/_types.py",
        "hal/_kernels.py"]
    stamp = after["shared/servo_states.py"]
    _edit(tree_copy / "shared/servo_states.py", "\n_EDITED = 1\n")
    assert _stamps(tree_copy)["hal/_kernels.py"] != after["hal/_kernels.py"]
    assert _stamps(tree_copy)["shared/servo_states.py"] != stamp


def test_no_kernel_source_imports_itself_through_any_module():
    # No cycle among the kernel sources, nor through a wrapper: a cycle would put every
    # module on it into every other's key (the docstring of a wrapper recompiling kernels).
    for path in numba_cache.kernel_paths():
        assert path not in closure(path), path.relative_to(REPO)


def test_the_reader_finds_every_form_of_import(tmp_path, monkeypatch):
    for rel in ("pkg/__init__.py", "pkg/a.py", "pkg/b.py", "pkg/c.py", "pkg/sub/__init__.py",
                "pkg/sub/d.py", "pkg/e.py", "pkg/f.py"):
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_text("")
    (tmp_path / "pkg/sub/d.py").write_text(
        "import os, pkg.a as alias  # a comment\n"
        "from pkg import (\n    b,  # noqa\n    c,\n)\n"
        "from .. import e\n"
        "from . import nothing_here\n"
        "def lazy():\n    from pkg.f import name\n"
        "import numpy\n")
    monkeypatch.setattr(numba_cache, "_ROOT", tmp_path)
    found = {p.relative_to(tmp_path).as_posix()
             for p in numba_cache.imported_sources(tmp_path / "pkg/sub/d.py")}
    assert found == {"pkg/a.py", "pkg/b.py", "pkg/c.py", "pkg/e.py", "pkg/sub/__init__.py",
                     "pkg/f.py"}


_PROBE = """
import numpy as np
from shared.dynamics import DynamicsModel
from shared.config import load_config
m, v, g = DynamicsModel(load_config().machine).mvg(np.zeros(6), np.zeros(6))
print(repr(g.tolist()))
"""


@pytest.mark.slow
@pytest.mark.timeout(900)    # two cold compiles of the kinematics: 71 s quiet, > 120 s at load 4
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


_CACHE_PROBE = """
import sys
from shared.numba_cache import is_cached, on_first_compile
fired = []
on_first_compile(lambda: fired.append(1))
before = is_cached("hal/_loopback_kernels.py")
import hal._loopback_kernels
print(before, bool(fired), is_cached("hal/_loopback_kernels.py"))
"""


@pytest.mark.slow
@pytest.mark.timeout(900)    # a cold compile, stretched by the machine's load
def test_is_cached_and_the_first_compile_follow_the_key_of_the_module(tmp_path):
    # The real cache (start's is_cached, on_first_compile): the loopback's kernels (four
    # small ones) compiled once; an edit of a wrapper leaves them cached, an edit of a
    # source they import compiles them again.
    for folder in ("shared", "hal"):
        shutil.copytree(REPO / folder, tmp_path / folder,
                        ignore=shutil.ignore_patterns("__pycache__"))
    env = {**os.environ, "PYTHONPATH": str(tmp_path), "NUMBA_CACHE_DIR": str(tmp_path / "nc")}

    def probe():
        done = subprocess.run([sys.executable, "-c", _CACHE_PROBE], cwd=tmp_path, env=env,
                              capture_output=True, text=True, timeout=100)
        assert done.returncode == 0, done.stderr
        return done.stdout.split()

    assert probe() == ["False", "True", "True"]          # cold: compiled, then cached
    for wrapper in ("hal/loopback_hardware.py", "hal/_scaling.py"):
        _edit(tmp_path / wrapper, '\n"""A docstring."""\n_EDITED = 1\n')
    assert probe() == ["True", "False", "True"]          # loaded, nothing compiled
    _edit(tmp_path / "hal" / "_watchdog.py", "\n_EDITED = 1\n")   # a source it imports
    assert probe() == ["False", "True", "True"]


def test_an_entry_point_compiles_at_its_first_call_for_its_one_signature_only():
    from numba import types

    @numba_cache.entry(types.float64(types.Array(types.float64, 1, "C", readonly=True)))
    def total(a):
        return a.sum()

    assert total.signatures == []                          # nothing at the definition
    assert total(np.arange(3.0)) == 3.0                     # a writable array: converted
    assert total.signatures == [(types.Array(types.float64, 1, "C", readonly=True),)]
    with pytest.raises(TypeError, match="No matching definition"):
        total(np.arange(3, dtype=np.float32))               # never a second compilation
    with pytest.raises(TypeError, match="No matching definition"):
        total(np.zeros((3, 2))[:, 0])                       # nor for another layout
    numba_cache.load(total)                                 # loaded already: nothing more
    assert len(total.signatures) == 1


def test_a_first_call_of_the_wrong_types_compiles_the_signature_and_is_refused():
    from numba import types

    @numba_cache.entry(types.int64(types.int64))
    def twice(x):
        return 2 * x

    with pytest.raises(TypeError, match="No matching definition"):
        twice(np.zeros(2))
    assert twice.signatures == [(types.int64,)] and twice(4) == 8


_ENTRIES_PROBE = """
import shared.dynamics, shared.kinematics
from shared.numba_cache import compiled_signatures
print(sorted(k for k, n in compiled_signatures().items() if ".call_" in k and n))
"""


def test_importing_the_kinematics_and_dynamics_compiles_no_entry_point():
    done = subprocess.run([sys.executable, "-c", _ENTRIES_PROBE], cwd=REPO,
                          capture_output=True, text=True, timeout=100)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"


def test_an_entry_point_never_compiled_reads_as_not_cached():
    import shared.dynamics

    shared.dynamics.warm_up()
    rel = "shared/dynamics/_assemble.py"
    assert numba_cache.is_cached(rel, ("call_mvg", "call_forces_batch"))
    assert not numba_cache.is_cached(rel, ("call_mvg", "no_such_entry"))
