"""Benchmark of the kernel cache's key: what an edit of one module recompiles, and how long.

In a copy of the packages (``--tree``, default this checkout) with its own
``NUMBA_CACHE_DIR``, a fresh process imports every module of ``KERNEL_SOURCES`` and loads
every entry point (every kernel loads, or compiles: eager signatures at import, entry points
at ``numba_cache.load``) and reports the seconds and the kernels compiled, by module
(numba's "numba:compile" events). It does so cold, warm, then after each
edit in turn (cumulative, each on the cache the previous run left):

    doc:PATH   a word added to PATH's module docstring (no line moves)
    code:PATH  a constant appended to PATH (its kernels' lines do not move)

    python scripts/bench_kernel_cache.py [--tree DIR] [EDIT ...]
    python scripts/bench_kernel_cache.py doc:hal/_scaling.py code:hal/_kernels.py

Wall-clock seconds on a shared machine: the load average is printed with each run.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PACKAGES = ("shared", "hal", "dsp_node", "pc_host")

_PROBE = r"""
import importlib, json, sys, time
t0 = time.perf_counter()
from numba.core import event
compiled = {}
class Count(event.Listener):
    def on_start(self, ev):
        name = ev.data["dispatcher"].py_func.__module__
        compiled[name] = compiled.get(name, 0) + 1
    def on_end(self, ev):
        pass
event.register("numba:compile", Count())
from numba.core.dispatcher import Dispatcher
from shared.numba_cache import KERNEL_SOURCES, load
for rel in KERNEL_SOURCES:
    module = importlib.import_module(rel[:-3].replace("/", "."))
    # Entry points compile at their first call, not at import: load each here.
    load(*(d for d in vars(module).values()
           if isinstance(d, Dispatcher) and hasattr(d, "entry_signature")))
print(json.dumps({"s": time.perf_counter() - t0, "compiled": compiled}))
"""


def probe(tree: Path, env: dict) -> dict:
    done = subprocess.run([sys.executable, "-c", _PROBE], cwd=tree, env=env,
                          capture_output=True, text=True, timeout=1200)
    if done.returncode != 0:
        sys.exit(f"the probe failed:\n{done.stderr}")
    return json.loads(done.stdout.splitlines()[-1])


def apply(tree: Path, edit: str) -> None:
    kind, _, rel = edit.partition(":")
    path = tree / rel
    if kind not in ("doc", "code") or not path.is_file():
        sys.exit(f"edit {edit!r}: expected doc:PATH or code:PATH of a file in the tree")
    text = path.read_text()
    if kind == "code":
        path.write_text(text + "\n_BENCH_EDIT = 1\n")
        return
    quote = text.find('"""')
    if quote < 0:
        sys.exit(f"edit {edit!r}: {rel} has no docstring")
    path.write_text(text[:quote + 3] + "(edited) " + text[quote + 3:])


def report(label: str, run: dict) -> None:
    total = sum(run["compiled"].values())
    by_module = ", ".join(f"{m} {n}" for m, n in sorted(run["compiled"].items())) or "nothing"
    print(f"{label:<40} {run['s']:7.1f} s  load {os.getloadavg()[0]:4.1f}  "
          f"{total:3d} compiled: {by_module}", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tree", type=Path, default=REPO, help="the checkout to copy")
    parser.add_argument("edits", nargs="*", metavar="EDIT", help="doc:PATH or code:PATH")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench_kernel_cache_") as tmp:
        tree = Path(tmp)
        for folder in PACKAGES:
            shutil.copytree(args.tree / folder, tree / folder,
                            ignore=shutil.ignore_patterns("__pycache__"))
        env = {**os.environ, "PYTHONPATH": str(tree), "NUMBA_CACHE_DIR": str(tree / "nc")}
        report("cold", probe(tree, env))
        report("warm", probe(tree, env))
        for edit in args.edits:
            apply(tree, edit)
            time.sleep(0.01)            # a new mtime for numba's own stamp as well
            report(f"after {edit}", probe(tree, env))


if __name__ == "__main__":
    main()
