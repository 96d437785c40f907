"""A child process's tie to its launcher: it learns the launcher's death from its first
instructions, not after the reparenting.

Two means, both needed:

- ``prctl(PR_SET_PDEATHSIG, sig)`` (Linux, through ctypes): the kernel sends ``sig`` to this
  process the moment the thread that forked it ends. It covers the whole start-up, a numba
  compile inside C included (the signal handler then runs at the next bytecode). It is set
  after the fork, so a launcher that died in between is never signalled for: hence
- the launcher's PID passed on the command line (``--launcher-pid``) and compared with
  ``os.getppid()`` once the death signal is armed, and then wherever a loop asks
  (``launcher_gone``). A parent PID read at start (what ``ServoLoop`` used to do) is
  already 1, or a subreaper's, when the launcher died first.

Elsewhere (no prctl) only the PID check holds, at the loop's liveness period.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import signal
import sys

PR_SET_PDEATHSIG = 1


def arm_death_signal(signum: int = signal.SIGTERM) -> bool:
    """Ask the kernel to send ``signum`` to this process when its parent ends; True if armed
    (Linux), False where the call does not exist or fails."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        return libc.prctl(PR_SET_PDEATHSIG, ctypes.c_ulong(signum), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def launcher_gone(launcher_pid: int | None) -> bool:
    """Whether the launcher of PID ``launcher_pid`` is no longer this process's parent (it
    ended: the process was reparented); False if there is no launcher (None)."""
    return launcher_pid is not None and os.getppid() != launcher_pid


def bind_to_launcher(launcher_pid: int | None, signum: int = signal.SIGTERM) -> bool:
    """Arm the death signal and check the launcher is still the parent; True if it is gone
    already (the caller stops at once). With no launcher (None: started by hand) nothing is
    armed: a terminal's hang-up (SIGHUP) is the caller's own signal handling."""
    if launcher_pid is None:
        return False
    arm_death_signal(signum)
    return launcher_gone(launcher_pid)
