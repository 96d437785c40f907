"""``spm config show`` and ``spm config describe``: the resolved configuration and its keys."""

from __future__ import annotations

import argparse
import sys

from rich.console import Console
from rich.padding import Padding
from rich.table import Table
from rich.text import Text

from pc_host.cli._common import config_from_args
from pc_host.cli._console import stdout_console
from shared.config import Config, config_to_toml, describe, plant_departures
from shared.config._schema import flatten, to_plain
from shared.errors import ConfigError, Problem


def add_parser(subparsers, parents) -> None:
    p = subparsers.add_parser("config", help="show the resolved configuration or its keys")
    sub = p.add_subparsers(dest="config_command", required=True, metavar="ACTION")
    show = sub.add_parser("show", parents=parents,
                          help="print the resolved configuration (defaults <- file <- --set)")
    show.set_defaults(run=run_show)
    keys = sub.add_parser("describe", parents=parents,
                          help="list every key with its value, unit, allowed range and meaning")
    keys.add_argument("prefix", nargs="?", default="",
                      help="only keys starting with this, e.g. 'actuator' or 'hal.sim'")
    keys.set_defaults(run=run_describe)


def run_show(args: argparse.Namespace) -> int:
    sys.stdout.write(config_to_toml(config_from_args(args)))
    return 0


# Below this many columns the five-column table wraps every cell to a few letters a line:
# each key is then a heading line and its meaning indented under it.
_TABLE_MIN_WIDTH = 120
_TITLE = "configuration keys (plant.<section>.* may override any machine key)"


def run_describe(args: argparse.Namespace, console: Console | None = None) -> int:
    console = console or stdout_console()
    config = config_from_args(args)
    values = flatten(to_plain(config))
    rows = []
    for key, spec in describe(Config):
        if not key.startswith(args.prefix):
            continue
        value = values.get(key)
        shown = "array" if isinstance(value, list) and len(str(value)) > 40 else str(value)
        allowed = spec.expected("").strip()
        if spec.unit:
            allowed = allowed.replace(f"[{spec.unit}]", "").strip()
        rows.append((key, shown, spec.unit, allowed, spec.doc))
    departures = _departure_rows(config, args.prefix)
    if not rows and not departures:
        sections = sorted({key.split(".")[0] for key, _ in describe(Config)})
        raise ConfigError([Problem("PREFIX", repr(args.prefix),
                                   "the start of a key: no key starts with it (sections: "
                                   + ", ".join(sections) + ")")], "arguments")
    if console.width >= _TABLE_MIN_WIDTH:
        table = Table(title=_TITLE)
        table.add_column("key", no_wrap=True)
        for column in ("value", "unit", "allowed", "meaning"):
            table.add_column(column, overflow="fold")
        for row in rows:
            table.add_row(*row)
        console.print(table)
    else:
        _print_narrow(console, rows)
    _print_departures(console, departures)
    return 0


def _print_narrow(console: Console, rows) -> None:
    console.print(Text(_TITLE, style="bold"))
    for key, shown, unit, allowed, doc in rows:
        head = Text(key, style="bold")
        head.append(f" = {shown}" + (f" {unit}" if unit else ""))
        if allowed:
            head.append(f"  ({allowed})", style="dim")
        console.print(head)
        if doc:
            console.print(Padding(Text(doc), (0, 0, 0, 4)))


def _departure_rows(config: Config, prefix: str) -> list:
    """The simulated plant's departures from the nominal machine, as the run report lists
    them: all under ``plant`` (or no prefix), else those of the keys asked for."""
    everything = "plant.departures".startswith(prefix)
    return [row for row in plant_departures(config) if everything or row[0].startswith(prefix)]


def _print_departures(console: Console, rows: list) -> None:
    if not rows:
        return
    console.print(Text("\nthe simulated plant departs from the nominal machine "
                       "(nominal -> true):", style="bold"))
    for what, nominal, true in rows:
        line = Text(f"  {what}: ", style="bold")
        line.append(f"{_value(nominal)} -> {_value(true)}")
        console.print(line)


def _value(value) -> str:
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, list):
        return "[" + ", ".join(_value(v) for v in value) + "]"
    return str(value)
