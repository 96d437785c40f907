"""Fuzz: generated bad configurations (wrong types, NaN, inf, integers beyond int64 or a float,
values beyond a bound, wrong shapes, unknown keys, tables where values go and values where
tables go) give one ConfigError with exactly one problem per bad item, naming the item,
through load_config, and exit 2 with one line per problem and no traceback through
``spm config show --config FILE``. Bounded: small max_examples."""

from __future__ import annotations

import contextlib
import io
import json
import math
import tempfile
import typing
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pc_host.cli import main
from shared.config import MACHINE_SECTIONS, Config, describe, load_config
from shared.config._schema import Spec
from shared.errors import ConfigError

FUZZ = settings(max_examples=60, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow])


def _kinds() -> dict[str, type]:
    """Full key -> its Python type, from the sections' annotations."""
    out: dict[str, type] = {}

    def walk(cls, path):
        hints = typing.get_type_hints(cls)
        for name, tp in hints.items():
            f = cls.__dataclass_fields__.get(name)
            if f is None or not f.init:
                continue
            key = f"{path}.{name}" if path else name
            if f.metadata.get("section"):
                walk(tp, key)
            elif "spec" in f.metadata:
                out[key] = tp
    walk(Config, "")
    return out


KINDS = _kinds()
SPECS: dict[str, Spec] = dict(describe(Config))
KEYS = sorted(SPECS)
TABLES = sorted({key.rsplit(".", 1)[0] for key in KEYS if "." in key})
HUGE_INT = 10 ** 400


def bad_values(key: str) -> st.SearchStrategy:
    """Values that are wrong for ``key`` whatever the rest of the configuration is."""
    tp, spec = KINDS[key], SPECS[key]
    table = st.just({"a": 1})
    if tp is bool:
        return st.sampled_from([1, 0.0, "true", [True], {"a": True}])
    if tp is str:
        wrong = [5, 1.5, True, ["sim"], {"a": "b"}]
        if spec.choices:
            wrong.append("not-one-of-them")
        if key == "hal.board":
            wrong += ["no_such_board", "spm_not_installed_vendor:Port"]
        return st.sampled_from(wrong)
    numbers = [math.nan, math.inf, -math.inf, HUGE_INT, "1.0", True, {"a": 1}]
    beyond = []
    for bound in (spec.le, spec.lt):
        if bound is not None:
            beyond.append(bound * 10 + 1 if bound > 0 else 1e300)
    for bound in (spec.ge, spec.gt):
        if bound is not None:
            beyond.append(bound * 10 - 1 if bound < 0 else -1)
    if tp is int:
        wrong = [*numbers, 1.5, 2 ** 63, -(2 ** 63) - 1]
        return st.sampled_from(wrong + [int(b) for b in beyond])
    if tp is float:
        return st.sampled_from(numbers + [[1.0]] + beyond)
    # an array of numbers of spec.shape
    shape = spec.shape or (1,)

    def full(value):
        for n in reversed(shape):
            value = [value] * n
        return value

    wrong_shape = full(0.0)[:-1] if shape[0] > 1 else full(0.0) + [0.0]
    return st.one_of(st.sampled_from([
        5.0, "text", wrong_shape, full(math.nan), full(math.inf), full("0"), full(True),
        full(HUGE_INT), full(beyond[0]) if beyond else full(math.nan)]), table)


@st.composite
def bad_item(draw, allowed: list[str]) -> tuple[list[str], object, str]:
    """(key path, value, the key its problem names): one bad item."""
    kind = draw(st.sampled_from(["value", "value", "value", "unknown key", "value for a table"]))
    if kind == "value":
        key = draw(st.sampled_from([k for k in KEYS if k.split(".")[0] in allowed]))
        return key.split("."), draw(bad_values(key)), key
    if kind == "unknown key":
        table = draw(st.sampled_from([t for t in TABLES if t.split(".")[0] in allowed]
                                     or allowed))
        key = f"{table}.no_such_key"
        return key.split("."), draw(st.sampled_from([1, "x", [1.0], {"a": 1}])), key
    table = draw(st.sampled_from([t for t in TABLES if t.split(".")[0] in allowed] or allowed))
    return table.split("."), draw(st.sampled_from([3, "text", [1, 2], True])), table


@st.composite
def bad_configs(draw):
    """1..3 bad items in distinct top-level sections (so that each is its own problem)."""
    sections = draw(st.lists(st.sampled_from(sorted({k.split(".")[0] for k in KEYS})),
                             min_size=1, max_size=3, unique=True))
    return [draw(bad_item([s])) for s in sections]


def toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf") \
            if math.isinf(value) else repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{k} = {toml_value(v)}" for k, v in value.items()) + " }"
    return "[" + ", ".join(toml_value(v) for v in value) + "]"


def toml_file(items) -> str:
    """One TOML document with every item as ``[table] key = value`` (root keys first)."""
    root = [f"{path[0]} = {toml_value(value)}" for path, value, _ in items if len(path) == 1]
    tables = [f"[{'.'.join(path[:-1])}]\n{path[-1]} = {toml_value(value)}"
              for path, value, _ in items if len(path) > 1]
    return "\n".join(root + tables) + "\n"


def load_problems(text: str):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bad.toml"
        path.write_text(text)
        try:
            load_config(path)
        except ConfigError as exc:
            return exc.problems
    raise AssertionError(f"accepted:\n{text}")


@FUZZ
@given(bad_configs())
def test_each_bad_item_is_one_problem_naming_it(items):
    found = load_problems(toml_file(items))
    assert sorted(p.key for p in found) == sorted(key for _, _, key in items), found
    for p in found:
        assert p.found and p.expected, p


@FUZZ
@given(bad_item([name for name in MACHINE_SECTIONS]))
def test_a_bad_plant_override_is_one_problem_naming_it(item):
    path, value, key = item
    (problem,) = load_problems(toml_file([(["plant", *path], value, "")]))
    assert problem.key == f"plant.{key}", problem


@settings(FUZZ, max_examples=25)
@given(bad_configs())
def test_spm_config_show_exits_2_with_one_line_per_problem(items):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bad.toml"
        path.write_text(toml_file(items))
        err, out = io.StringIO(), io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
            code = main(["config", "show", "--config", str(path)])
    lines = err.getvalue().splitlines()
    assert code == 2 and out.getvalue() == ""
    assert lines[0] == f"spm config: {path}: {len(items)} problem(s)", lines
    assert len(lines) == 1 + len(items) and "Traceback" not in err.getvalue()
    for (_, _, key), line in zip(sorted(items, key=lambda i: i[2]), sorted(lines[1:])):
        assert line.startswith(f"  {key}: found "), line
