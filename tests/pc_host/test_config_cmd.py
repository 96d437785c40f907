"""``spm config describe`` lists the plant's departures; ``spm config show`` keeps them."""

from __future__ import annotations

import argparse
import io

from pc_host.cli import main
from pc_host.cli._config_cmd import run_describe
from pc_host.cli._console import CliConsole
from shared.config import load_config, plant_departures
from shared.config._schema import to_plain


def describe(prefix: str, *overrides: str, width: int = 80) -> str:
    out = io.StringIO()
    args = argparse.Namespace(prefix=prefix, config=None, overrides=list(overrides))
    assert run_describe(args, CliConsole(file=out, width=width)) == 0
    return out.getvalue()


def test_describe_lists_the_departures_nominal_to_true():
    text = describe("")
    assert "the simulated plant departs from the nominal machine (nominal -> true):" in text
    assert "  platform.mass_kg: 89 -> 96.4\n" in text
    assert "  actuator.damping_ns_per_m: 80 -> 100\n" in text
    assert "  plant.coulomb_friction_n: [0, 0, 0, 0, 0, 0] -> [10, 10, 10, 10, 10, 10]" in text
    assert max(len(line) for line in text.splitlines()) <= 80


def test_describe_of_a_section_lists_its_own_departures_only():
    text = describe("actuator", "actuator.damping_ns_per_m=60")
    assert "  actuator.damping_ns_per_m: 60 -> 75\n" in text
    assert "platform.mass_kg:" not in text
    assert "platform." not in describe("hal.sim")
    assert "departs" not in describe("hal.sim")


def test_describe_with_a_wide_console_lists_them_too():
    assert "  platform.mass_kg: 89 -> 96.4" in describe("plant", width=160)


def test_show_then_load_keeps_the_departures(tmp_path, capsys):
    overrides = ["--set", "platform.mass_kg=70", "--set", "plant.departures.damping_factor=1.5"]
    assert main(["config", "show", *overrides]) == 0
    shown = tmp_path / "shown.toml"
    shown.write_text(capsys.readouterr().out)
    again = load_config(shown)
    expected = load_config(None, overrides[1::2])
    assert to_plain(again.plant.machine.platform) == to_plain(expected.plant.machine.platform)
    assert plant_departures(again) == plant_departures(expected)
    assert again.plant.machine.actuator.damping_ns_per_m == 120.0
