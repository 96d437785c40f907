"""A small declarative schema: typed, unit-carrying, range-checked frozen sections.

A section is a frozen dataclass whose fields are made with :func:`param` (a value) or
:func:`section` (a nested section). :func:`build` turns a nested ``dict`` (from TOML) into
instances, collecting *every* problem with its full key path instead of stopping at the
first; :func:`to_plain` goes back to plain Python for printing and layering. A section class
may define ``_check(self) -> list[Problem]`` for rules that span fields; its keys are
relative to the section.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from shared.errors import Problem

# Integers go into int64 fields (records, counters, times in ns); a float holds at most this.
INT64_MIN, INT64_MAX = -(2 ** 63), 2 ** 63 - 1
_FLOAT_MAX = float(np.finfo(float).max)


@dataclass(frozen=True)
class Spec:
    """What a parameter is: its unit, meaning and allowed values."""

    unit: str = ""
    doc: str = ""
    ge: float | None = None
    gt: float | None = None
    le: float | None = None
    lt: float | None = None
    shape: tuple[int, ...] | None = None
    choices: tuple[Any, ...] | None = None

    def expected(self, kind: str) -> str:
        parts = [kind]
        if self.shape:
            parts.append("of shape " + "x".join(map(str, self.shape)))
        bounds = [
            f"{op} {_bound(v)}"
            for op, v in ((">=", self.ge), (">", self.gt), ("<=", self.le), ("<", self.lt))
            if v is not None
        ]
        if bounds:
            parts.append(" and ".join(bounds))
        if self.choices:
            parts.append("one of " + ", ".join(map(repr, self.choices)))
        if self.unit:
            parts.append(f"[{self.unit}]")
        return " ".join(parts)


def _bound(v: float) -> str:
    """``v`` short (1e+08) where that is exact, else whole (9223372036854775807)."""
    return f"{v:g}" if float(f"{v:g}") == v else str(v)


def frozen_array(value: Any) -> np.ndarray:
    """A float64 copy of ``value`` that cannot be written to."""
    arr = np.array(value, dtype=float)
    arr.setflags(write=False)
    return arr


def param(default: Any, unit: str = "", doc: str = "", **limits: Any) -> Any:
    """A parameter field with a default, a unit, a description and limits (see Spec)."""
    spec = Spec(unit=unit, doc=doc, **limits)
    if isinstance(default, (list, tuple, np.ndarray)):
        arr = frozen_array(default)
        return field(default_factory=lambda: arr, metadata={"spec": spec})
    return field(default=default, metadata={"spec": spec})


def section(cls: type, doc: str = "") -> Any:
    """A nested section field, defaulting to the section's own defaults."""
    return field(default_factory=cls, metadata={"section": True, "doc": doc})


def _type_name(tp: Any) -> str:
    return {float: "a number", int: "an integer", bool: "true or false", str: "a string"}.get(
        tp, "an array of numbers"
    )


def _convert(tp: Any, value: Any, spec: Spec, key: str, problems: list[Problem]) -> Any:
    """Check one value against its type and spec; return it converted, or None (problem noted)."""
    expected = spec.expected(_type_name(tp))
    found = repr(value)
    if tp is bool:
        if not isinstance(value, bool):
            problems.append(Problem(key, found, expected))
            return None
        return value
    if tp is str:
        if not isinstance(value, str) or (spec.choices and value not in spec.choices):
            problems.append(Problem(key, found, expected))
            return None
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            problems.append(Problem(key, found, expected))
            return None
        if not INT64_MIN <= value <= INT64_MAX:
            problems.append(Problem(key, f"{_short(found)} (overflows a 64-bit integer)",
                                    expected))
            return None
        arr = np.array([float(value)])
    elif tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            problems.append(Problem(key, found, expected))
            return None
        if isinstance(value, int) and abs(value) > _FLOAT_MAX:
            problems.append(Problem(key, f"{_short(found)} (overflows a float)", expected))
            return None
        arr = np.array([float(value)])
    else:  # numpy array
        try:
            if not all(_is_number(v) for v in np.array(value, dtype=object).ravel()):
                raise TypeError("not all numbers")
            arr = np.array(value, dtype=float)
        except OverflowError:
            problems.append(Problem(key, f"{_short(found)} (a number that overflows a float)",
                                    expected))
            return None
        except (TypeError, ValueError):
            problems.append(Problem(key, found, expected))
            return None
        if spec.shape and arr.shape != spec.shape:
            shape = "x".join(map(str, arr.shape)) or "scalar"
            problems.append(Problem(key, f"shape {shape}", expected))
            return None
    if not np.all(np.isfinite(arr)):
        problems.append(Problem(key, found, expected + " (finite)"))
        return None
    bad = np.zeros(arr.shape, dtype=bool)
    for bound, cmp in ((spec.ge, np.less), (spec.gt, np.less_equal),
                       (spec.le, np.greater), (spec.lt, np.greater_equal)):
        if bound is not None:
            bad |= cmp(arr, bound)
    if np.any(bad):
        problems.append(Problem(key, found, expected))
        return None
    if tp is int:
        return int(value)
    if tp is float:
        return float(value)
    return frozen_array(arr)


def check_value(tp: type, value: Any, spec: Spec, key: str) -> tuple[Any, Problem | None]:
    """One value judged as a configuration key's is (type ``tp``, finite, ``spec``'s bounds):
    (the value converted, None) or (None, the Problem naming ``key``). For values that come
    from elsewhere than a TOML file: command-line numbers (``shared.options``)."""
    problems: list[Problem] = []
    converted = _convert(tp, value, spec, key, problems)
    return (None, problems[0]) if problems else (converted, None)


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _short(text: str) -> str:
    """A found value of at most 40 characters (a 400-digit integer is not shown whole)."""
    return text if len(text) <= 40 else f"{text[:20]}...{text[-8:]} ({len(text)} characters)"


def build(cls: type, raw: Any, path: str, problems: list[Problem]) -> Any:
    """Build section ``cls`` from ``raw`` (a dict), appending problems; None if any were found.

    Keys missing from ``raw`` take the section's defaults; unknown keys are problems.
    """
    if not isinstance(raw, dict):
        problems.append(Problem(path, repr(raw), f"a table [{path}]"))
        return None
    hints = typing.get_type_hints(cls)
    # Only parameters and sections are keys; other fields (derived values) are not.
    fields = {f.name: f for f in dataclasses.fields(cls)
              if f.init and (f.metadata.get("section") or "spec" in f.metadata)}
    known = [*fields, *getattr(cls, "EXTRA_KEYS", ())]
    before = len(problems)
    for key in raw:
        if key not in known:
            problems.append(Problem(_join(path, key), "an unknown key",
                                    "one of: " + ", ".join(known)))
    values: dict[str, Any] = {}
    for name, f in fields.items():
        key = _join(path, name)
        if f.metadata.get("section"):
            values[name] = build(hints[name], raw.get(name, {}), key, problems)
        elif name in raw:
            values[name] = _convert(hints[name], raw[name], f.metadata["spec"], key, problems)
    if len(problems) > before:
        return None
    obj = cls(**values)
    check = getattr(obj, "_check", None)
    if check is not None:
        for p in check():
            problems.append(Problem(_join(path, p.key), p.found, p.expected))
    return None if len(problems) > before else obj


def to_plain(obj: Any) -> dict[str, Any]:
    """The section as nested dicts of plain Python values (lists for arrays)."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(obj):
        if not f.init or not (f.metadata.get("section") or "spec" in f.metadata):
            continue
        value = getattr(obj, f.name)
        if f.metadata.get("section"):
            out[f.name] = to_plain(value)
        elif isinstance(value, np.ndarray):
            out[f.name] = value.tolist()
        else:
            out[f.name] = value
    return out


def flatten(tree: dict[str, Any], path: str = "") -> dict[str, Any]:
    """Nested plain dicts (:func:`to_plain`) as {full key path: value}."""
    out: dict[str, Any] = {}
    for key, value in tree.items():
        full = _join(path, key)
        out.update(flatten(value, full) if isinstance(value, dict) else {full: value})
    return out


def describe(cls: type, path: str = "") -> list[tuple[str, Spec]]:
    """Every parameter of section ``cls`` with its full key and spec, in declaration order."""
    rows: list[tuple[str, Spec]] = []
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        if f.metadata.get("section"):
            rows += describe(hints[f.name], _join(path, f.name))
        elif "spec" in f.metadata:
            rows.append((_join(path, f.name), f.metadata["spec"]))
    return rows


def _join(path: str, key: str) -> str:
    """Full key path; an empty ``key`` (a problem of the whole section) names the section."""
    if not key:
        return path
    return f"{path}.{key}" if path else key


def format_float(x: float) -> str:
    """Shortest round-tripping TOML float."""
    if math.isfinite(x) and x == int(x) and abs(x) < 1e15:
        return f"{x:.1f}"
    return repr(float(x))
