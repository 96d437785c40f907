"""A deadline for each test of the suite, so that a driver that blocks cannot hang it.

Why a signal and not a thread: a watchdog thread cannot stop the main thread, only ask it
(``_thread.interrupt_main`` acts at the next bytecode, never inside a blocking call).
SIGALRM does: its handler runs in the main thread as soon as the blocked system call
returns with EINTR (sleep, select, read on a device, a socket), and raises there, inside
the driver's call, so the traceback shows where the driver blocked. The exception is a
BaseException, not an Exception: ``Board.read``/``write`` catch every Exception of a
driver (the hot path never raises), and a timeout must get through them.

Two layers, both bounded:

- soft, at ``seconds``: SIGALRM raises SuiteTimeout (a failure of that test; the run goes
  on with the next one). Main thread on a POSIX system only.
- hard, as long again later (at most ``HARD_GRACE_S``): for a call that does not return
  even to a signal (a C extension that retries on EINTR, a held lock, a driver that
  catches BaseException), faulthandler prints every thread's stack and ends the process
  (exit code 1). Everywhere.
"""

from __future__ import annotations

import faulthandler
import os
import signal
import sys
import threading
import traceback
from contextlib import contextmanager

HARD_GRACE_S = 10.0      # at most, after the soft deadline, before the process is ended
DEFAULT_TIMEOUT_S = 60.0  # per test phase; the built-in boards' tests take < 3 s each


# The terminal's stderr as it was when the plugin loaded (``-p`` loads it before pytest
# captures fd 2): the hard layer's stacks must survive the process it ends.
def _terminal_fd() -> int | None:
    try:
        return os.dup(sys.__stderr__.fileno())
    except (AttributeError, OSError, ValueError):   # no stderr (an embedded interpreter)
        return None


_TERMINAL_FD = _terminal_fd()


class SuiteTimeout(BaseException):
    """A test of the board suite ran past its deadline (see the module docstring)."""


@contextmanager
def deadline(seconds: float, what: str):
    """Run the body with a deadline of ``seconds`` (> 0); ``what`` names it in the
    message (e.g. the test). A non-positive ``seconds`` sets none."""
    if seconds <= 0:
        yield
        return
    soft = (hasattr(signal, "setitimer")
            and threading.current_thread() is threading.main_thread())

    def expired(signum, frame):
        __tracebackhide__ = True     # pytest: the traceback ends in the driver's call
        raise SuiteTimeout(
            f"{what}: no return within {seconds:g} s, stopped here (a call into the board "
            f"that blocks? the traceback shows where; --test-timeout S, under pytest "
            f"--board-test-timeout S, sets the limit)")

    previous = installed = None
    try:                 # armed inside the try: an early alarm still disarms everything
        if soft:
            previous = signal.signal(signal.SIGALRM, expired)
            installed = True
            signal.setitimer(signal.ITIMER_REAL, seconds)
        if _TERMINAL_FD is not None:
            faulthandler.dump_traceback_later(seconds + min(seconds, HARD_GRACE_S),
                                              exit=True, file=_TERMINAL_FD)
        yield
    finally:
        if _TERMINAL_FD is not None:
            faulthandler.cancel_dump_traceback_later()
        if installed:    # None: a handler installed from C, not restorable: the default
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, signal.SIG_DFL if previous is None else previous)


def raised_at(exc: BaseException) -> str:
    """" at FILE:LINE in FUNCTION": where ``exc`` was raised (for a SuiteTimeout, the call
    it stopped, not the signal handler); "" if it carries no traceback."""
    frames = [f for f in traceback.extract_tb(exc.__traceback__) if f.filename != __file__]
    if not frames:
        return ""
    where = frames[-1]
    return f" at {where.filename}:{where.lineno} in {where.name}"
