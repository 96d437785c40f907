"""Stale-cache guard of the compiled kernels: one list of kernel sources, keyed on content.

numba's on-disk cache (``cache=True``) stamps each function's cache with the content of the
module that holds it, and nothing else. A kernel that calls kernels of *another* module
(the dynamics call ``shared.kinematics.kernels``; the PC cycle calls both) has their machine
code compiled into its own, so after an edit of the callee's module it would go on running
the old code, byte-identical output and all.

:func:`install` puts one locator in front of numba's own: for every file in
:data:`KERNEL_SOURCES` it asks numba's default locators where the cache lives (so
``NUMBA_CACHE_DIR``, the in-tree ``__pycache__`` and the user-wide cache are all honoured
exactly as numba chooses them) and stamps the cache with a SHA-256 of the *contents* of
every file in the list. An edit of any kernel source then invalidates every kernel's cache;
numba recompiles and overwrites it. Each kernel module calls ``install()`` before its first
``@njit``. (An explicit ``NUMBA_CACHE_LOCATOR_CLASSES`` replaces numba's list and with it
this guard: that variable is for numba's own tests, leave it unset.)
"""

from __future__ import annotations

import functools
import hashlib
import os
from pathlib import Path

from numba.core import caching, event

_ROOT = Path(__file__).resolve().parents[1]

# Every module with ``cache=True`` kernels, relative to the repo root, and every module whose
# contents those kernels are compiled from (the tuple layouts, the parameter indices). A
# test walks the tree for ``cache=True`` and fails on a module missing here.
KERNEL_SOURCES = (
    "shared/numba_cache.py",
    "shared/records.py",          # the dynamics record's layout is compiled into the cycle
    "shared/servo_states.py",     # the board fault bits, compiled into the servo tick
    "shared/_hdr_kernels.py",     # the loops' latency recorder (HdrHistogram's layout)
    "shared/kinematics/kernels.py",
    "shared/kinematics/_tuples.py",
    "shared/dynamics/_params.py",
    "shared/dynamics/_tuples.py",
    "shared/dynamics/_kernels.py",
    "shared/dynamics/_assemble.py",
    "shared/dynamics/_cycle_kernel.py",
    "dsp_node/_kernels.py",       # the servo tick's (estimator, law, supervision inputs)
    "hal/_port.py",               # the converters' ranges and status bits, compiled in
    "hal/_types.py",              # hal.Status bits, compiled in
    "hal/_kernels.py",            # the board's device logic (Board.read / Board.write)
    "hal/_watchdog.py",           # the board timer's rule, compiled into the loopback's model
    "hal/_loopback_kernels.py",   # the loopback board's simulated hardware and its registers
)


def kernel_paths() -> tuple[Path, ...]:
    """Absolute paths of :data:`KERNEL_SOURCES`."""
    return tuple(_ROOT / p for p in KERNEL_SOURCES)


def sources_digest(paths=None) -> bytes:
    """SHA-256 over the contents of ``paths`` (default: every kernel source), in list order.

    A missing file counts as empty (its name still enters the hash), so that a module not yet
    written does not break the others' caching.
    """
    paths = kernel_paths() if paths is None else tuple(Path(p) for p in paths)
    stamps = []
    for p in paths:
        try:
            st = os.stat(p)
            stamps.append((str(p), st.st_mtime_ns, st.st_size))
        except OSError:
            stamps.append((str(p), -1, -1))
    return _digest(tuple(stamps))


@functools.lru_cache(maxsize=8)
def _digest(stamps: tuple) -> bytes:
    # Keyed on (path, mtime, size) like numba's own hash, so an edit during a run re-hashes.
    h = hashlib.sha256()
    for path, _, size in stamps:
        h.update(path.encode())
        if size >= 0:
            try:
                h.update(Path(path).read_bytes())
            except OSError:
                pass
        h.update(b"\0")
    return h.digest()


class KernelSetLocator(caching._CacheLocator):
    """Numba's own cache location for a kernel module, stamped with all kernel sources."""

    def __init__(self, inner: caching._CacheLocator):
        self._inner = inner

    def __getattr__(self, name):
        # numba reads a few private attributes of its locators (``_py_file`` in warnings).
        return getattr(self._inner, name)

    def ensure_cache_path(self):
        self._inner.ensure_cache_path()

    def get_cache_path(self):
        return self._inner.get_cache_path()

    def get_disambiguator(self):
        return self._inner.get_disambiguator()

    def get_source_stamp(self):
        return ("kernel-set-sha256", sources_digest())

    @classmethod
    def from_function(cls, py_func, py_file):
        try:
            if Path(py_file).resolve() not in kernel_paths():
                return None
        except OSError:
            return None
        for other in caching.CacheImpl._locator_classes:
            if other is cls:
                continue
            inner = other.from_function(py_func, py_file)
            if inner is not None:
                return cls(inner)
        return None


def install() -> None:
    """Put :class:`KernelSetLocator` first in numba's locator list (idempotent)."""
    classes = caching.CacheImpl._locator_classes
    if classes and classes[0] is KernelSetLocator:
        return
    if KernelSetLocator in classes:
        classes.remove(KernelSetLocator)
    classes.insert(0, KernelSetLocator)


def compiled_signatures() -> dict[str, int]:
    """``module.function -> number of compiled specialisations`` of every numba dispatcher in
    the kernel modules imported so far; a rise between two calls is a compilation."""
    import sys

    from numba.core.dispatcher import Dispatcher

    counts = {}
    for rel in KERNEL_SOURCES:
        name = rel[:-3].replace("/", ".")
        module = sys.modules.get(name)
        for attr, obj in vars(module).items() if module else ():
            if isinstance(obj, Dispatcher) and obj.__module__ == name:
                counts[f"{name}.{attr}"] = len(obj.signatures)
    return counts


class _FirstCompile(event.Listener):
    """Calls ``announce()`` once, at the first compilation it sees."""

    def __init__(self, announce):
        self.announce, self.fired = announce, False

    def on_start(self, ev) -> None:
        if not self.fired:
            self.fired = True
            self.announce()

    def on_end(self, ev) -> None:
        pass


def on_first_compile(announce) -> None:
    """Call ``announce()`` (no arguments) once, when numba first compiles a function in this
    process. numba emits its "numba:compile" event only on a cache miss (a kernel loaded
    from the on-disk cache emits none), so it fires exactly when a start-up will be slow (a
    new checkout, an edited kernel source) and never on a warm one. Install it before the
    first kernel module is imported (their eager signatures compile at import)."""
    event.register("numba:compile", _FirstCompile(announce))


def _placeholder() -> None:     # a function for the locators, which read its code object
    pass


def _cache_dir(path: Path) -> Path | None:
    """Where numba keeps the cache of the kernels in ``path`` (its own locators' choice)."""
    for other in caching.CacheImpl._locator_classes:
        if other is KernelSetLocator:
            continue
        locator = other.from_function(_placeholder, str(path))   # reads its line number
        if locator is not None:
            return Path(locator.get_cache_path())
    return None


def is_cached(rel: str) -> bool:
    """Whether the kernels of the kernel source ``rel`` (a path of KERNEL_SOURCES) are in
    numba's on-disk cache for the present sources, read from the cache's index files as
    numba reads them (numba's version, then the source stamp this module's locator gives):
    for every function of the module the newest index must be fresh. Imports no kernel. A
    module whose function was removed or moved keeps an old index and reads as not cached
    (a needless warm-up, never a missed one)."""
    import pickle

    import numba

    path = _ROOT / rel
    where = _cache_dir(path)
    if where is None:
        return False
    newest: dict[str, Path] = {}
    for index in where.glob(f"{path.stem}.*.nbi"):
        function = index.name.rsplit("-", 1)[0]
        if function not in newest or index.stat().st_mtime > newest[function].stat().st_mtime:
            newest[function] = index
    stamp = ("kernel-set-sha256", sources_digest())
    for index in newest.values():
        try:
            with open(index, "rb") as f:
                if pickle.load(f) != numba.__version__:
                    return False
                fresh, overloads = pickle.loads(f.read())
        except (OSError, pickle.UnpicklingError, EOFError, ValueError):
            return False
        if fresh != stamp or not overloads:
            return False
    return bool(newest)
