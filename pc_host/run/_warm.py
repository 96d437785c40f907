"""The DSP's kernels compiled beside the PC's, on a new checkout.

numba compiles a module's kernels when it is imported (eager signatures), one after the
other in one process: the PC's (kinematics, then the dynamics that call them) when the CLI
loads its commands, the DSP's (the servo tick, the board, the latency recorder: none calls
a kernel of the PC's) when the DSP process starts. ``start(command)``, called by the CLI's
entry before anything is imported, starts ``python -m dsp_node --warm-up`` when the DSP's
kernels are not in numba's cache (``shared.numba_cache.is_cached``) and the command will
need them (``spm run``, ``sim``, ``dsp``, ``warm-up``): the two sets then compile on two
cores at once. ``wait()`` (before the DSP-side kernels are loaded: the DSP started, the
lock-step harness imported, spm dsp's exec) lets it finish; ``end()`` (the CLI's last act)
stops one that still runs. The child knows its launcher (``--launcher-pid``: it dies with
it) and prints nothing; if it fails, the DSP compiles its kernels itself, as before.
"""

from __future__ import annotations

import os
import subprocess
import sys

DSP_KERNELS = ("dsp_node/_kernels.py", "hal/_kernels.py", "shared/_hdr_kernels.py")
PC_KERNELS = ("shared/kinematics/kernels.py", "shared/dynamics/_kernels.py",
              "shared/dynamics/_assemble.py", "shared/dynamics/_cycle_kernel.py")
COMMANDS = ("run", "sim", "dsp", "warm-up")     # the commands that load the DSP's kernels
# A compile stopped early is killed after this: numba writes its cache files beside and
# renames them, so a killed compile leaves no half entry, and a Ctrl-C waits for no one.
_END_TIMEOUT_S = 0.5

_child: subprocess.Popen | None = None


def needed() -> bool:
    """Whether some DSP kernel is not in numba's cache."""
    from shared.numba_cache import is_cached

    return not all(is_cached(rel) for rel in DSP_KERNELS)


def start(command: str | None) -> subprocess.Popen | None:
    """Start the DSP's compile for ``command`` (the subcommand's name) if it needs one."""
    global _child
    if command not in COMMANDS or _child is not None or not needed():
        return _child
    _child = subprocess.Popen(
        [sys.executable, "-m", "dsp_node", "--warm-up", "--launcher-pid", str(os.getpid())],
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
