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
"""

from __future__ import annotations

import os
import signal

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
EXIT_INTERRUPTED = 130


class _State:
    def __init__(self) -> None:
        self.command = "spm"
        self.signal: int | None = None     # the first stop signal received
        self.count = 0
        self.raised = False
        self.stops: list = []              # controlled stops, innermost last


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
    if _state.stops and _state.count == 1:
        _say(f"stopping: {name} received (a controlled stop; again to stop at once)")
        _state.stops[-1]()
        return
    _state.raised = True
    _say(f"stopping: {name} received" + (" (at once)" if _state.count > 1 else ""))
    raise KeyboardInterrupt


def install(command: str = "spm") -> dict:
    """Handle the stop signals from now on, for ``command`` (the name the messages give;
    ``name_command`` renames it once the arguments are parsed). Returns the handlers it
    replaced, for ``restore`` (main called in-process, by a test)."""
    _state.__init__()
    _state.command = command
    return {s: signal.signal(s, _handle) for s in STOP_SIGNALS}


def restore(previous: dict) -> None:
    for s, h in previous.items():
        signal.signal(s, h if h is not None else signal.SIG_DFL)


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
