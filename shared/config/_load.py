"""Loading the configuration in layers: built-in defaults <- TOML file <- ``--set`` overrides.

A file may hold only some sections or keys; the rest come from the layer below. Every
problem in every layer is collected and raised together as one :class:`ConfigError`.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import tomllib
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from shared.config._config import Config
from shared.config._departures import departed_sections
from shared.config._machine import MACHINE_SECTIONS, Machine
from shared.config._rules import plant_rules
from shared.config._schema import build, flatten, format_float, to_plain
from shared.errors import ConfigError, Problem


def default_layer() -> dict[str, Any]:
    """The built-in defaults as a plain nested dict (the bottom layer).

    The plant's true machine is not in it: :func:`resolve` derives it from the nominal one.
    """
    return to_plain(Config())


def load_config(path: str | Path | None = None, overrides: Sequence[str] = ()) -> Config:
    """The configuration from the defaults, the file at ``path`` and ``section.key=value`` items.

    Raises ConfigError listing every problem (key path, found, expected).
    """
    problems: list[Problem] = []
    raw = default_layer()
    source = "built-in defaults"
    if path is not None:
        source = str(path)
        _merge(raw, _read_toml(Path(path), problems), "", problems)
    for item in overrides:
        keys, value = parse_override(item, problems)
        if keys:
            layer: dict[str, Any] = {}
            node = layer
            for k in keys[:-1]:
                node = node.setdefault(k, {})
            node[keys[-1]] = value
            _merge(raw, layer, "", problems)
    if overrides:
        source += " with --set"
    config = resolve(raw, problems)
    if problems or config is None:
        raise ConfigError(problems, source)
    return config


def resolve(raw: dict[str, Any], problems: list[Problem]) -> Config | None:
    """Build the Config (and the plant's true machine) from one merged layer dict.

    The plant is the nominal machine changed by ``[plant.departures]`` (relative to whatever
    nominal machine is loaded, so that ``--set actuator.damping_ns_per_m=60`` keeps the
    damping mismatch and a 50 kg platform gets 10 % more payload, not the default's 96.4 kg)
    with the user's ``[plant.<section>]`` keys laid over it: those win.
    """
    raw = copy.deepcopy(raw)
    plant_raw = raw.get("plant")
    plant_overrides: dict[str, Any] = {}
    if isinstance(plant_raw, dict):
        plant_overrides = {k: plant_raw.pop(k) for k in MACHINE_SECTIONS if k in plant_raw}
    config = build(Config, raw, "", problems)
    if config is None:
        return None
    true_raw = departed_sections(config, config.plant.departures)
    _merge(true_raw, plant_overrides, "plant", problems)
    sections = {}
    written = flatten(plant_overrides, "plant")
    nominal = flatten(to_plain(config))
    for name in MACHINE_SECTIONS:
        cls = type(getattr(config, name))
        before = len(problems)
        sections[name] = build(cls, true_raw[name], f"plant.{name}", problems)
        problems[before:] = [_as_written(p, written, nominal) for p in problems[before:]]
    if problems:
        return None
    true = Machine(**sections)
    # The simulated board powers up there: it must fit the plant's own stroke.
    problems += true.geometry.stroke_problems(
        "hal.sim.power_up_offset", config.hal.sim_power_up_pose,
        "the plant ([geometry] with the [plant.geometry] overrides) at "
        "hal.homing.reference_pose plus this")
    problems += plant_rules(config, true)
    if problems:
        return None
    plant = dataclasses.replace(config.plant, machine=true)
    return dataclasses.replace(config, plant=plant)


def _as_written(problem: Problem, written: dict[str, Any], nominal: dict[str, Any]) -> Problem:
    """A problem of a derived plant key (``plant.platform.mass_kg`` made from the nominal
    ``platform.mass_kg`` by ``[plant.departures]``) named by the key the user wrote, with
    the derived value; a ``[plant.<section>]`` key the user wrote stays as it is."""
    key = problem.key
    machine_key = key.removeprefix("plant.")
    # Written as a value or as a table (flatten gives its entries: ``key.a``).
    if key in written or any(w.startswith(key + ".") for w in written) \
            or machine_key not in nominal:
        return problem
    return Problem(machine_key, f"{nominal[machine_key]!r}, which [plant.departures] makes "
                                f"{problem.found} on the simulated plant ({key})",
                   problem.expected)


def parse_override(item: str, problems: list[Problem]) -> tuple[list[str], Any]:
    """``'section.key=value'`` -> (['section', 'key'], value); value read as TOML, else a string."""
    key, sep, text = item.partition("=")
    keys = [k.strip() for k in key.split(".")]
    if not sep or not all(keys):
        problems.append(Problem(f"--set {item!r}", "no 'section.key=value' form",
                                "section.key=value, e.g. platform.mass_kg=96.4"))
        return [], None
    try:
        value = tomllib.loads(f"v = {text.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = text.strip()  # a bare word such as board=sim
    return keys, value


def _read_toml(path: Path, problems: list[Problem]) -> dict[str, Any]:
    try:
        return tomllib.loads(path.read_bytes().decode("utf-8-sig"))
    except UnicodeDecodeError as exc:
        problems.append(Problem(str(path), f"bytes that are not UTF-8 (at byte {exc.start})",
                                "a UTF-8 TOML file"))
    except FileNotFoundError:
        problems.append(Problem(str(path), "no such file", "a readable TOML file"))
    except OSError as exc:
        problems.append(Problem(str(path), f"unreadable ({exc.strerror})", "a readable TOML file"))
    except tomllib.TOMLDecodeError as exc:
        problems.append(Problem(str(path), f"invalid TOML ({exc})", "a valid TOML file"))
    return {}


def _merge(dst: dict[str, Any], src: dict[str, Any], path: str, problems: list[Problem]) -> None:
    """Lay ``src`` over ``dst`` in place; a table given a non-table value is a problem."""
    for key, value in src.items():
        full = f"{path}.{key}" if path else key
        if isinstance(dst.get(key), dict):
            if isinstance(value, dict):
                _merge(dst[key], value, full, problems)
            else:
                problems.append(Problem(full, repr(value), f"a table [{full}]"))
        else:
            dst[key] = value


def config_to_toml(config: Config) -> str:
    """The resolved configuration as TOML that loads back to the same configuration.

    The plant's machine is written as ``[plant.departures]`` and, in ``[plant.<section>]``,
    its differences from the nominal machine changed by those departures.
    """
    plain = to_plain(config)
    departed = departed_sections(config, config.plant.departures)
    true = {name: to_plain(getattr(config.plant.machine, name)) for name in MACHINE_SECTIONS}
    plain["plant"].update(_difference(true, departed))
    lines: list[str] = []
    _write_table(lines, plain, "")
    return "\n".join(lines).strip() + "\n"


def _difference(a: dict[str, Any], b: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in a.items():
        if isinstance(value, dict):
            sub = _difference(value, b[key])
            if sub:
                out[key] = sub
        elif value != b[key]:
            out[key] = value
    return out


def _write_table(lines: list[str], table: dict[str, Any], path: str) -> None:
    scalars = {k: v for k, v in table.items() if not isinstance(v, dict)}
    if path and (scalars or not table):
        lines.append(f"\n[{path}]")
    for key, value in scalars.items():
        lines.append(f"{key} = {_toml_value(value)}")
    for key, value in table.items():
        if isinstance(value, dict):
            _write_table(lines, value, f"{path}.{key}" if path else key)


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return format_float(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return json.dumps(value)  # JSON's string escapes are TOML basic-string escapes
    if value and isinstance(value[0], list):
        return "[\n" + "".join(f"    {_toml_value(v)},\n" for v in value) + "]"
    return "[" + ", ".join(_toml_value(v) for v in value) + "]"
