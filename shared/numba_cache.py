"""Stale-cache guard of the compiled kernels: each kernel's cache keyed on the sources it
depends on, and on nothing else.

numba's on-disk cache (``cache=True``) stamps each function's cache with the modification
time and size of the module that holds it, and nothing else. A kernel that calls kernels of
*another* module (the dynamics call ``shared.kinematics.kernels``; the PC cycle calls both)
or compiles in its constants (a record layout, a status bit) has their machine code or values
in its own, so after an edit of that module it would go on running the old code,
byte-identical output and all.

:func:`install` puts one locator in front of numba's own: for a function of a module in
:data:`KERNEL_SOURCES` it asks numba's default locators where the cache lives (so
``NUMBA_CACHE_DIR``, the in-tree ``__pycache__`` and the user-wide cache are all honoured
exactly as numba chooses them) and stamps the cache with :func:`module_digest`: a SHA-256
over the contents of the module's *dependencies*, the kernel sources it imports,
transitively, itself included (:func:`dependencies`; the imports are read from the text,
through any project module in between). An edit of one kernel source then recompiles its
own kernels and those of the modules that import it, no other; a module outside the list
(a wrapper that calls the kernels, its docstrings and all) is in no key. This module
compiles into no kernel and is in no key; a change of the key's form changes
:data:`STAMP_TAG`. Each kernel module calls ``install()`` before its first ``@njit``. (An
explicit ``NUMBA_CACHE_LOCATOR_CLASSES`` replaces numba's list and with it this guard: that
variable is for numba's own tests, leave it unset.)
"""

from __future__ import annotations

import functools
import hashlib
import os
import re
from pathlib import Path
from types import MethodType

from numba import njit
from numba.core import caching, event

_ROOT = Path(__file__).resolve().parents[1]

# Every module with ``cache=True`` kernels, relative to the repo root, and every module whose
# contents those kernels are compiled from (the tuple layouts, the parameter indices, the
# status bits). A test walks the tree for ``cache=True`` and fails on a module missing here;
# another, on a cycle among them or a kernel source that imports a module calling its kernels.
KERNEL_SOURCES = (
    "shared/records.py",          # the dynamics record's layout is compiled into the cycle
    "shared/servo_states.py",     # the board fault bits, compiled into the servo tick
    "shared/_hdr_kernels.py",     # the loops' latency recorder (HdrHistogram's layout)
    "shared/dpram/_kernels.py",   # the setpoint FIFO's pop and its crc32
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
STAMP_TAG = "kernel-deps-sha256"   # the first word of every stamp this guard gives


def kernel_paths() -> tuple[Path, ...]:
    """Absolute paths of :data:`KERNEL_SOURCES`."""
    return tuple(Path(f) for f in _kernel_files(str(_ROOT), KERNEL_SOURCES))


# Paths are plain strings below: every kernel's stamp walks its dependencies again (an edit
# during a run is seen), and pathlib costs ~15 ms a walk on a loaded machine.
@functools.lru_cache(maxsize=8)
def _kernel_files(root: str, sources: tuple) -> tuple[str, ...]:
    return tuple(os.path.join(root, *rel.split("/")) for rel in sources)


def _stat(path: str) -> tuple:
    try:
        st = os.stat(path)
        return (path, st.st_mtime_ns, st.st_size)
    except OSError:
        return (path, -1, -1)


# An import statement at the start of a line: ``from X import a, b`` (or a parenthesised
# list over several lines) and ``import a.b as c, d``. Read from the text, not a syntax tree
# (20 ms a file to parse on a loaded machine, at every process's start): an import-like line
# in a docstring at most adds a dependency, never drops one. Comments go first (a comment in
# a parenthesised list may hold a parenthesis).
_IMPORT = re.compile(r"^[ \t]*(?:from[ \t]+(\.*[\w.]*)[ \t]+import[ \t]+(\([^)]*\)|[^\n]*)"
                     r"|import[ \t]+([^\n]*))", re.MULTILINE)
_COMMENT = re.compile(r"#[^\n]*")


@functools.lru_cache(maxsize=256)
def _parsed(stamp: tuple, root: str) -> tuple[bytes, tuple[str, ...]]:
    """(SHA-256 of the contents, the project modules it imports) of the file of ``stamp``
    (path, mtime, size: numba's own key, so that an edit during a run reads it again),
    modules under ``root``. A missing file counts as empty."""
    try:
        with open(stamp[0], "rb") as f:
            source = f.read() if stamp[2] >= 0 else b""
    except OSError:
        source = b""
    return (hashlib.sha256(source).digest(),
            _imported_files(source.decode(errors="replace"), stamp[0], root))


@functools.lru_cache(maxsize=1024)
def _module_file(root: str, name: str) -> str | None:
    """The file of the module ``name`` (dotted) under ``root``, or None (not the project's)."""
    if not name or name.startswith(".") or ".." in name:
        return None
    base = os.path.join(root, *name.split("."))
    for path in (base + ".py", os.path.join(base, "__init__.py")):
        if os.path.isfile(path):
            return path
    return None


def _imported_files(source: str, path: str, root: str) -> tuple[str, ...]:
    """The project modules that ``source`` (the module at ``path``) imports, anywhere in it:
    ``import a.b``, ``from a import b`` (b a module, else a), relative forms included."""
    rel = os.path.relpath(os.path.dirname(path), root)
    package = () if rel == "." or rel.startswith("..") else tuple(rel.split(os.sep))
    names = []
    for base, listed, plain in _IMPORT.findall(_COMMENT.sub("", source)):
        if plain:
            names += [n.split()[0] for n in plain.split(",") if n.strip()]
            continue
        level = len(base) - len(base.lstrip("."))
        if level:
            name = base.lstrip(".")
            base = ".".join((*package[:len(package) - level + 1], *([name] if name else [])))
        for word in (item.split()[0] for item in listed.strip("()").split(",") if item.strip()):
            names.append(f"{base}.{word}" if _module_file(root, f"{base}.{word}") else base)
    return tuple(sorted({f for n in names if (f := _module_file(root, n)) is not None}))


def imported_sources(path) -> tuple[Path, ...]:
    """The project modules the module at ``path`` imports itself (anywhere in it)."""
    return tuple(Path(f) for f in _parsed(_stat(os.path.realpath(path)), str(_ROOT))[1])


def _closure(path: str) -> tuple[str, ...]:
    root = str(_ROOT)
    seen, todo = set(), [path]
    while todo:
        p = todo.pop()
        if p not in seen:
            seen.add(p)
            todo.extend(_parsed(_stat(p), root)[1])
    return tuple(f for f in _kernel_files(root, KERNEL_SOURCES) if f in seen)


def dependencies(path) -> tuple[Path, ...]:
    """The kernel sources the module at ``path`` depends on: itself (if it is one) and every
    kernel source it imports, transitively, through any project module in between (a
    package's ``__init__`` that re-exports kernels, a module with the type a kernel source
    takes). Absolute paths, in :data:`KERNEL_SOURCES` order."""
    return tuple(Path(f) for f in _closure(os.path.realpath(path)))


def _digest(files) -> bytes:
    root, h = str(_ROOT), hashlib.sha256()
    for f in files:
        h.update(f.encode())
        h.update(_parsed(_stat(f), root)[0])
    return h.digest()


def sources_digest(paths=None) -> bytes:
    """SHA-256 over the contents of ``paths`` (default: every kernel source), in order: each
    file's name, then the digest of its contents."""
    return _digest(_kernel_files(str(_ROOT), KERNEL_SOURCES) if paths is None
                   else [str(p) for p in paths])


def module_digest(path) -> bytes:
    """The key of the kernels of the module at ``path``: :func:`sources_digest` of its
    :func:`dependencies`."""
    return _digest(_closure(os.path.realpath(path)))


def source_stamp(path) -> tuple[str, str]:
    """The source stamp the guard gives the caches of the kernels in ``path``."""
    return (STAMP_TAG, module_digest(path).hex())


class KernelSetLocator(caching._CacheLocator):
    """Numba's own cache location for a kernel module, stamped with its dependencies."""

    def __init__(self, inner: caching._CacheLocator, source: str):
        self._inner = inner
        self._source = source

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
        return source_stamp(self._source)

    @classmethod
    def from_function(cls, py_func, py_file):
        try:
            source = os.path.realpath(py_file)
        except (OSError, TypeError, ValueError):
            return None
        if source not in _kernel_files(str(_ROOT), KERNEL_SOURCES):
            return None
        for other in caching.CacheImpl._locator_classes:
            if other is cls:
                continue
            inner = other.from_function(py_func, py_file)
            if inner is not None:
                return cls(inner, source)
        return None


def install() -> None:
    """Put :class:`KernelSetLocator` first in numba's locator list (idempotent)."""
    classes = caching.CacheImpl._locator_classes
    if classes and classes[0] is KernelSetLocator:
        return
    if KernelSetLocator in classes:
        classes.remove(KernelSetLocator)
    classes.insert(0, KernelSetLocator)


def entry(signature, **options):
    """Decorator of a kernel that Python calls (an entry point): ``njit(cache=True)``,
    compiled (or loaded from numba's on-disk cache) for its one ``signature`` (a numba
    signature with its return type) at its first call or at :func:`load`, and never for
    another: a later call with other types is numba's TypeError ("No matching definition"),
    never a compilation, exactly as an eager ``njit(signature)``. Unlike one, importing the
    module compiles nothing: a process compiles only the entry points it calls (a cold
    ``spm run`` uses 5 of the 11 of the kinematics and dynamics; docs/running.md).
    Not for a kernel that compiled code calls (it would type it for its own arguments)."""
    def wrap(py_func):
        dispatcher = njit(cache=True, **options)(py_func)
        dispatcher.entry_signature = signature
        # numba's dispatcher calls ``_compile_for_args`` when no compiled version matches
        # the arguments and compiling is allowed, then calls what it returns with them:
        # load the one signature, forbid any other, and dispatch again.
        dispatcher._compile_for_args = MethodType(_compile_once, dispatcher)
        return dispatcher
    return wrap


def _compile_once(dispatcher, *args, **kws):
    load(dispatcher)
    return dispatcher


def load(*dispatchers) -> None:
    """Compile (or load from the cache) each :func:`entry` for its signature now, if its
    first call has not already (a process does it before its real-time part)."""
    for dispatcher in dispatchers:
        if dispatcher._can_compile:
            dispatcher.compile(dispatcher.entry_signature)
            dispatcher.disable_compile()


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


class _EveryCompile(event.Listener):
    """Calls ``hook()`` at the start of every compilation it sees."""

    def __init__(self, hook):
        self.hook = hook

    def on_start(self, ev) -> None:
        self.hook()

    def on_end(self, ev) -> None:
        pass


def on_every_compile(hook) -> None:
    """Call ``hook()`` (no arguments) whenever numba starts compiling a function in this
    process (a cache miss, as ``on_first_compile``); register it once a process."""
    event.register("numba:compile", _EveryCompile(hook))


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


def is_cached(rel: str, functions: tuple[str, ...] = ()) -> bool:
    """Whether the kernels of the kernel source ``rel`` (a path of KERNEL_SOURCES) are in
    numba's on-disk cache for the present sources, read from the cache's index files as
    numba reads them (numba's version, then the source stamp this module's locator gives):
    for every function the module defines now the newest index must be fresh, and each of
    ``functions`` (entry points compiled at their first call, :func:`entry`, which a module
    has no index of until then) must have one. Imports no kernel. The index of a function
    that was removed or moved to another module stays in the cache folder (numba never
    deletes one): it is not one of the module's now and is passed over, or a checkout that
    moved a kernel would read as never cached (a warm-up at every start)."""
    import pickle
    import re

    import numba

    path = _ROOT / rel
    where = _cache_dir(path)
    if where is None:
        return False
    defined = set(re.findall(r"^\s*def\s+(\w+)\s*\(", path.read_text(), re.M))
    newest: dict[str, Path] = {}
    for index in where.glob(f"{path.stem}.*.nbi"):
        function = index.name.rsplit("-", 1)[0]
        if function.split(".")[-1] not in defined:
            continue
        if function not in newest or index.stat().st_mtime > newest[function].stat().st_mtime:
            newest[function] = index
    if not {f"{path.stem}.{name}" for name in functions} <= set(newest):
        return False
    stamp = source_stamp(path)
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
