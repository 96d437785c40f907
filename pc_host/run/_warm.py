"""The kernels a command uses, compiled on both cores at once on a new checkout.

numba compiles each entry point of the PC's kinematics and dynamics at its first call, for
its one signature (``shared.numba_cache.entry``), and the DSP's kernels (the servo tick, the
board, the latency recorder) when their modules are imported. ``start(command)``, called by
the CLI's entry before anything is imported, starts ``python -m dsp_node --warm-up`` when
the DSP's kernels (``DSP_KERNELS``, its start model's dynamics among them) are not in
numba's cache (``shared.numba_cache.is_cached``) and the command will need them (``spm
run``, ``sim``, ``dsp``, ``warm-up``); ``load_pc(command)``, right after it, loads (compiles,
on a new checkout) the entry points the command's PC side calls (``PC_ENTRIES``) in this
process meanwhile: the two sets then compile on two cores at once, and before the command
creates anything (a compile ended by a stop signal leaves nothing behind:
pc_host.cli._signals) or reaches a real-time part. ``wait()`` (before the DSP-side kernels
are loaded: the DSP started, the lock-step harness imported, spm dsp's exec) lets the child
finish; ``end()`` (the CLI's last act) stops one that still runs. The child knows its
launcher (``--launcher-pid``: it dies with it) and prints nothing; if it fails, the DSP
compiles its kernels itself, as before. Measured costs: docs/running.md.
"""

from __future__ import annotations

import os
import subprocess
import sys

# The DSP process's own kernels (source, entry points compiled at their first call); its
# start model is the PC's cycle (dsp_node._servo.start_model), which the PC compiles.
DSP_KERNELS = (("dsp_node/_kernels.py", ()), ("hal/_kernels.py", ()),
               ("shared/_hdr_kernels.py", ()))
# Every entry point of the PC's kernels (what spm warm-up loads and checks).
PC_KERNELS = (
    ("shared/kinematics/kernels.py", ("call_legs", "call_leg_motion", "call_leg_motion_batch",
                                      "call_lengths_batch", "call_forward",
                                      "call_forward_warm")),
    ("shared/dynamics/_assemble.py", ("call_mvg", "call_forces", "call_forces_batch",
                                      "call_mvg_batch")),
    ("shared/dynamics/_cycle_kernel.py", ("call_cycle",)))
COMMANDS = ("run", "sim", "dsp", "warm-up")     # the commands that load the DSP's kernels
# What each command's PC side calls (module, entry point), loaded before it creates anything:
# the cycle (the DSP's start model too), the checks (leg motion, forces), the plan (lengths),
# the report's FK. A command not listed compiles at the first call (spm check, ik,
# dynamics: before they write anything).
_CYCLE = ("shared.dynamics._cycle_kernel", "call_cycle")
_FORCES = ("shared.dynamics._assemble", "call_forces_batch")
_REPORT_FK = ("shared.kinematics.kernels", "call_forward_warm")
_RUN = (_CYCLE, ("shared.kinematics.kernels", "call_leg_motion_batch"),
        ("shared.kinematics.kernels", "call_lengths_batch"), _FORCES, _REPORT_FK)
PC_ENTRIES = {"run": _RUN, "sim": _RUN, "pc": _RUN, "soak": _RUN}
# Of those, what the child compiles after the DSP's own kernels, so that the two cores end
# together (measured at load 2, numba's compile events: the PC's share ended 21.3 s after
# the start, the child 25.1 s with the report's FK too, 1.7 s of it: that one is the PC's
# now); the PC loads them from the cache once the child is done. ``spm dsp`` has no PC to
# compile the start model's cycle: the child does.
CHILD_ENTRIES = {"run": (_FORCES,), "sim": (_FORCES,), "dsp": (_CYCLE,)}
# A compile stopped early is killed after this: numba writes its cache files beside and
# renames them, so a killed compile leaves no half entry, and a Ctrl-C waits for no one.
_END_TIMEOUT_S = 0.5

_child: subprocess.Popen | None = None


def needed() -> bool:
    """Whether some DSP kernel is not in numba's cache."""
    from shared.numba_cache import is_cached

    return not all(is_cached(rel, functions) for rel, functions in DSP_KERNELS)


def load_pc(command: str | None) -> None:
    """Load (compile, if they are not cached) the entry points ``command``'s PC side calls:
    its own share, then, once the child that compiles the rest has ended, the rest (from the
    cache; compiled here if the child failed)."""
    import importlib

    from shared.numba_cache import load

    def load_all(chosen) -> None:
        for module, name in chosen:
            load(getattr(importlib.import_module(module), name))

    entries = PC_ENTRIES.get(command, ())
    theirs = [e for e in CHILD_ENTRIES.get(command, ()) if e in entries] if _child else []
    load_all([e for e in entries if e not in theirs])
    if theirs:
        wait()
        load_all(theirs)


def start(command: str | None) -> subprocess.Popen | None:
    """Start the DSP's compile for ``command`` (the subcommand's name) if it needs one."""
    global _child
    if command not in COMMANDS or _child is not None or not needed():
        return _child
    loads = [f"{module}:{name}" for module, name in CHILD_ENTRIES.get(command, ())]
    _child = subprocess.Popen(
        [sys.executable, "-m", "dsp_node", "--warm-up", "--launcher-pid", str(os.getpid()),
         *(["--load", *loads] if loads else [])],
        stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return _child


def running() -> bool:
    return _child is not None and _child.poll() is None


def wait(timeout_s: float = 600.0) -> int | None:
    """Let the DSP's compile finish (None: none was started); its exit code. Polled, so
    that a stop signal's handler runs at once (pc_host.cli._signals)."""
    if _child is None:
        return None
    try:
        return _child.wait(timeout_s)
    except subprocess.TimeoutExpired:      # the DSP compiles what is missing itself
        end()
        return None


def kill() -> None:
    """SIGKILL the DSP's compile now (the CLI ending a compile from a signal: no waits)."""
    if _child is not None and _child.poll() is None:
        _child.kill()


def end() -> None:
    """Stop the DSP's compile if it still runs (SIGTERM, SIGKILL half a second later)."""
    global _child
    if _child is None:
        return
    if _child.poll() is None:
        _child.terminate()
        try:
            _child.wait(_END_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            _child.kill()
            _child.wait()
    _child = None
