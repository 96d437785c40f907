"""Board backends by name, as data: the built-in table and the plugins' entry points.

``hal`` imports and constructs backends (hal._registry); this module only knows their names,
so that the loader can refuse an unknown ``[hal] board`` without importing anything (shared/
must not import hal, and importing a vendor's driver to check a name could be slow or fail).
"""

from __future__ import annotations

import importlib.util
import re
import sys
from importlib.metadata import entry_points

from shared.errors import Problem

ENTRY_POINT_GROUP = "spm.hal.boards"

# name -> "module:attribute"; hal imports them lazily, when the board is chosen.
BUILTIN_BOARDS: dict[str, str] = {
    "sim": "hal.sim:SimPort",            # MuJoCo plant of the true machine
    "loopback": "hal.loopback:LoopbackPort",  # outputs wired to inputs; the driver template
}

_DOTTED = r"[A-Za-z_]\w*(?:\.[A-Za-z_]\w*)*"
_MODULE_CLASS = re.compile(rf"({_DOTTED}):({_DOTTED})")


def plugin_boards(on_duplicate=None) -> dict[str, str]:
    """Installed plugins: entry-point name -> "module:attribute" (the first of a name wins;
    ``on_duplicate(name, value, first_value)`` hears of each later one).

    Read from the packages' metadata; nothing is imported."""
    found: dict[str, str] = {}
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        found.setdefault(ep.name, ep.value)
        if ep.value != found[ep.name] and on_duplicate is not None:
            on_duplicate(ep.name, ep.value, found[ep.name])
    return found


def board_problems(name: str, key: str = "hal.board") -> list[Problem]:
    """A Problem for ``key`` (``hal.board``) unless ``name`` is a built-in board, an installed
    plugin or ``package.module:Class`` whose top-level package is importable (found, not
    imported: whether the class is there is known only when the board is created)."""
    if name in BUILTIN_BOARDS:
        return []                   # before reading every package's metadata (~5 ms)
    plugins = plugin_boards()
    if name in plugins:
        return []
    match = _MODULE_CLASS.fullmatch(name)
    if match:
        top = match.group(1).split(".")[0]
        if top in sys.modules or _findable(top):
            return []
        found = f"{name!r}, whose package {top!r} is not installed"
    else:
        found = repr(name)
    known = ", ".join([*BUILTIN_BOARDS, *sorted(set(plugins) - set(BUILTIN_BOARDS))])
    return [Problem(key, found,
                    f"a built-in board or installed plugin ({known}; plugins register under "
                    f"the entry-point group {ENTRY_POINT_GROUP!r}) or 'package.module:Class' "
                    "of an installed package")]


def _findable(top: str) -> bool:
    try:
        return importlib.util.find_spec(top) is not None
    except (ImportError, ValueError):
        return False
