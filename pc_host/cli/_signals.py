"""Stop signals for every ``spm`` command, installed once at the entry (``pc_host.cli.main``)
before anything slow is imported.

SIGINT, SIGTERM and SIGHUP mean one thing at any moment: stop. The first one is acknowledged
on stderr at once ("spm run: stopping: SIGINT received"). Then:

- inside a controlled stop (``Signals(stop)``, around a command's motion: ``spm run``,
  ``sim``, ``pc``, ``monitor``), ``stop()`` is called and the command ends at rest by
  itself; a second signal stops at once;
- anywhere else (imports that compile kernels, a long ``spm check``, a report being
  written) ``KeyboardInterrupt`` is raised where the program is: the finally clauses on the
  way out remove what the command made (segments, child processes);
- every further signal is acknowledged and otherwise ignored, so that the clean-up it
  interrupts runs to its end.

The command then exits ``EXIT_INTERRUPTED`` (130) whatever it would have returned, with no
traceback (``main``'s ``except KeyboardInterrupt``).

Python runs a handler only between two bytecodes of the main thread, and numba's LLVM passes
are long native calls (seconds each on a loaded machine: a Ctrl-C during a cold start was
answered 6-8 s late). So the C-level handler also wakes a thread (``signal.set_wakeup_fd``);
if the Python handler has not run ``GRACE_S`` later while a kernel compiles
(``track_compiles``), the thread ends the process itself, exit 130: a compile holds
nothing of the command's (kernels compile at import, before any segment, file or child but
the DSP's parallel compile, which dies with its launcher), and numba renames its cache
files into place, so a compile cut short leaves no half entry.
"""

from __future__ import annotations

import os
import select
import signal
import threading
import time

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
EXIT_INTERRUPTED = 130
GRACE_S = 0.5           # the Python handler's chance before the thread ends a compile
_POLL_S = 0.2           # how often the wake-up thread looks whether it should end


class _State:
    def __init__(self) -> None:
        self.command = "spm"
        self.signal: int | None = None     # the first stop signal received
        self.count = 0
        self.raised = False
        self.stops: list = []              # controlled stops, innermost last
        self.compiling = 0                 # numba compiles under way (nested)
        self.on_exit: list = []            # called before the thread ends a compile
        self.finished = False              # the command returned: only the exit is left


_state = _State()


def _say(text: str) -> None:
    try:
        os.write(2, f"{_state.command}: {text}\n".encode())
    except OSError:            # stderr closed (a terminal hung up): nobody to tell
        pass


def _handle(signum, _frame) -> None:
    _state.count += 1
    name = signal.Signals(signum).name
    if _state.signal is None:
        _state.signal = signum
    if _state.raised:
        _say(f"{name} received: already stopping")
        return
    if _state.finished:
        _say(f"{name} received: the command has ended, exiting")
        return
    if _state.stops and _state.count == 1:
        _say(f"stopping: {name} received (a controlled stop; again to stop at once)")
        _state.stops[-1]()
        return
    _state.raised = True
    _say(f"stopping: {name} received" + (" (at once)" if _state.count > 1 else ""))
    raise KeyboardInterrupt


class _Waker:
    """The thread the C-level handler wakes (``signal.set_wakeup_fd``)."""

    def __init__(self) -> None:
        self.read_fd, self.write_fd = os.pipe2(os.O_NONBLOCK | os.O_CLOEXEC)
        self.previous_fd = signal.set_wakeup_fd(self.write_fd, warn_on_full_buffer=False)
        self.done = False
        self.received = 0          # stop signals the C-level handler reported
        self.thread = threading.Thread(target=self._run, name="spm-signals", daemon=True)
        self.thread.start()

    def _run(self) -> None:
        while not self.done:
            if not select.select([self.read_fd], [], [], _POLL_S)[0]:
                continue
            try:
                got = os.read(self.read_fd, 64)
            except OSError:
                continue
            stops = [s for s in got if s in STOP_SIGNALS]
            self.received += len(stops)
            if stops and not self.done:
                time.sleep(GRACE_S)
                # The Python handler counts every signal it runs for: fewer than arrived
                # means the main thread has not run a bytecode since.
                if _state.count < self.received and _state.compiling and not self.done:
                    _end_compile(stops[0])

    def close(self) -> None:
        self.done = True
        signal.set_wakeup_fd(self.previous_fd)
        try:        # wake the thread's select now (no stop signal's number): no _POLL_S wait
            os.write(self.write_fd, b"\0")
        except OSError:            # the pipe is full of signal numbers: it is awake anyway
            pass
        self.thread.join(2 * _POLL_S + GRACE_S)
        os.close(self.read_fd)
        os.close(self.write_fd)


def _end_compile(signum: int) -> None:
    """From the wake-up thread: the main thread is inside a compile and has not answered."""
    _say(f"stopping: {signal.Signals(signum).name} received (ending the kernel compile)")
    for hook in _state.on_exit:
        try:
            hook()
        except Exception:          # nothing may keep the process from ending now
            pass
    os._exit(EXIT_INTERRUPTED)


_waker: _Waker | None = None


def install(command: str = "spm") -> dict:
    """Handle the stop signals from now on, for ``command`` (the name the messages give;
    ``name_command`` renames it once the arguments are parsed). Returns the handlers it
    replaced, for ``restore`` (main called in-process, by a test)."""
    global _waker
    _state.__init__()
    _state.command = command
    if _waker is None:
        _waker = _Waker()          # first: a signal from here on raises (no thread half-made)
    return {s: signal.signal(s, _handle) for s in STOP_SIGNALS}


def finished() -> None:
    """The command returned: a stop signal from now on (the interpreter's shutdown) is
    acknowledged and ignored, so the process exits with the command's code."""
    _state.finished = True


def restore(previous: dict) -> None:
    global _waker
    if _waker is not None:
        _waker.close()
        _waker = None
    for s, h in previous.items():
        signal.signal(s, h if h is not None else signal.SIG_DFL)


def track_compiles(on_exit=None) -> None:
    """Count numba's compiles (its "numba:compile" events; imports numba), so that a stop
    signal can end one (see the module's docstring); ``on_exit()`` is called first (the
    DSP's parallel compile killed). Once per process: numba's listeners are global."""
    from numba.core import event

    if on_exit is not None:
        _state.on_exit.append(on_exit)
    if getattr(track_compiles, "registered", False):
        return

    class Compiles(event.Listener):
        def on_start(self, ev) -> None:
            _state.compiling += 1

        def on_end(self, ev) -> None:
            _state.compiling -= 1

    event.register("numba:compile", Compiles())
    track_compiles.registered = True


def name_command(command: str) -> None:
    _state.command = command


def received() -> int | None:
    """The first stop signal received since ``install``, or None."""
    return _state.signal


class Signals:
    """``stop()`` on the first stop signal while inside (a controlled stop of spm pc, run,
    sim, monitor; safe: it only sets flags), instead of an interruption. Nests."""

    def __init__(self, stop):
        self.stop = stop

    def __enter__(self):
        _state.stops.append(self.stop)
        return self

    def __exit__(self, *exc):
        _state.stops.remove(self.stop)
