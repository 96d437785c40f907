"""Board backends by name: built-in ones and third-party ones from an entry-point group.

``[hal] board = "NAME"`` picks the backend. A backend is a RawPort subclass; built-in
backends are listed in BUILTIN_BOARDS (data in shared.config, whose loader checks the name;
not entry points, so that they work from a plain checkout without installing the package),
third-party packages add theirs under the entry-point
group ``spm.hal.boards`` (python-can's plugin interface)::

    [project.entry-points."spm.hal.boards"]
    myboard = "spm_myboard.port:MyBoardPort"

Modules are imported only when their backend is chosen, so a missing vendor library of one
backend never stops another. A built-in name cannot be taken over by a plugin (nor one
plugin's name by another's): the plugin is ignored, with a warning naming it. A name of
the form ``package.module:Class`` loads that class directly (for a driver under
development, before it is packaged). Every
failure is a StartupError naming the backend and what is missing.
"""

from __future__ import annotations

import importlib
import warnings

from hal._board import Board
from hal._port import TIMINGS, RawPort
from shared.config import BUILTIN_BOARDS, ENTRY_POINT_GROUP, plugin_boards
from shared.errors import StartupError


def _plugins() -> dict[str, str]:
    return plugin_boards(on_duplicate=lambda name, value, first: _ignored(
        name, value, f"another plugin's ({first!r})"))


_warned: set[tuple[str, str]] = set()    # (name, target) of ignored plugins, warned once


def _ignored(name: str, target: str, whose: str) -> None:
    if (name, target) not in _warned:
        _warned.add((name, target))
        warnings.warn(f"board plugin {name!r} = {target!r} (entry-point group "
                      f"{ENTRY_POINT_GROUP!r}) is ignored: the name is {whose}; register "
                      "it under another name", stacklevel=3)


def available_boards() -> dict[str, str]:
    """Every known backend name -> its "module:attribute" (built-ins first). A plugin
    whose name is taken is ignored, with a warning (once per plugin)."""
    boards = dict(BUILTIN_BOARDS)
    for name, target in _plugins().items():
        if name in boards:
            _ignored(name, target, f"a built-in board's ({boards[name]!r})")
        else:
            boards[name] = target
    return boards


def load_port_class(name: str) -> type[RawPort]:
    """The RawPort class of backend ``name``, imported now. Raises StartupError."""
    boards = available_boards()
    if name not in boards and ":" in name:      # "package.module:Class", not registered
        boards[name] = name
    if name not in boards:
        raise StartupError(
            f"board {name!r}: no such backend; known: {', '.join(sorted(boards))} "
            f"(a plugin registers one under the entry-point group {ENTRY_POINT_GROUP!r})")
    target = boards[name]
    module_name, _, attr = target.partition(":")
    if not module_name or not attr or not all(
            part.isidentifier() for part in (*module_name.split("."), *attr.split("."))):
        raise StartupError(
            f"board {name!r}: found no backend of that name and no 'package.module:Class' "
            f"form, expected one of {', '.join(sorted(available_boards()))} or "
            "package.module:Class")
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        # A module:Class typed as the name whose module is not there at all: a typo, not
        # a missing dependency of a registered plugin (which says what to install).
        if target == name and module_name.startswith(exc.name or "\0"):
            raise StartupError(
                f"board {name!r}: found no module {module_name!r}, expected an importable "
                f"module (known backends: {', '.join(sorted(available_boards()))})") from exc
        raise StartupError(
            f"board {name!r}: its module {module_name!r} needs the missing module "
            f"{exc.name!r} (install the package that provides it)") from exc
    except Exception as exc:
        raise StartupError(f"board {name!r}: importing {module_name!r} failed: "
                           f"{type(exc).__name__}: {exc}") from exc
    cls = module
    for part in attr.split(".") if attr else ():
        cls = getattr(cls, part, None)
        if cls is None:
            raise StartupError(f"board {name!r}: {module_name!r} has no attribute {attr!r}")
    if not (isinstance(cls, type) and issubclass(cls, RawPort)):
        raise StartupError(f"board {name!r}: {target!r} is not a hal.RawPort subclass")
    return cls


def create_board(config, name: str | None = None, *, timing: str = "realtime") -> Board:
    """An UNCONFIGURED Board on backend ``name`` (default ``config.hal.board``).

    ``timing`` is the runner's: ``"realtime"`` (the real-time loop: time is the caller's
    ``t_ns``) or ``"lockstep"`` (the lock-step harness: a simulated plant advances one write's
    period per write); a board that needs the wall clock refuses ``"lockstep"``. Call
    ``configure()`` next (that is where the port opens and vendor libraries load).
    """
    name = config.hal.board if name is None else name
    if timing not in TIMINGS:
        raise StartupError(f"board {name!r}: timing {timing!r}, expected one of "
                           f"{', '.join(map(repr, TIMINGS))}")
    cls = load_port_class(name)
    if timing == "lockstep" and cls.needs_wall_clock:
        raise StartupError(f"board {name!r}: cannot run in lock-step: its watchdog and timer "
                           "run on the wall clock (needs_wall_clock); use timing='realtime'")
    try:
        port = cls(config)
    except StartupError:
        raise
    except Exception as exc:
        raise StartupError(f"board {name!r}: constructing {cls.__name__} failed: "
                           f"{type(exc).__name__}: {exc}") from exc
    port.name = name
    port.timing = timing
    return Board(port, config)
