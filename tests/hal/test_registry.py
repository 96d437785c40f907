"""Backends by name: built-ins, entry-point plugins, module:Class paths, and the errors."""

from __future__ import annotations

import sys
import types
from importlib.metadata import EntryPoint

import pytest

import hal._registry as registry
import shared.config._boards as boards_table
from hal import ENTRY_POINT_GROUP, RawPort, available_boards, create_board, load_port_class
from hal.loopback import LoopbackPort
from hal.sim import SimPort
from shared.config import load_config
from shared.errors import StartupError


@pytest.fixture
def plugins(monkeypatch):
    """Install fake entry points of the board group: plugins({name: "module:attr"})."""
    def install(mapping):
        eps = [EntryPoint(name, value, ENTRY_POINT_GROUP) for name, value in mapping.items()]
        monkeypatch.setattr(boards_table, "entry_points",
                            lambda group: eps if group == ENTRY_POINT_GROUP else [])
    return install


@pytest.fixture
def fake_module(monkeypatch):
    def make(name, **attrs):
        mod = types.ModuleType(name)
        mod.__dict__.update(attrs)
        monkeypatch.setitem(sys.modules, name, mod)
        return mod
    return make


def test_builtins_by_name():
    assert load_port_class("sim") is SimPort
    assert load_port_class("loopback") is LoopbackPort
    assert {"sim", "loopback"} <= set(available_boards())


def test_the_config_picks_the_board():
    board = create_board(load_config(None, ["hal.board=loopback"]))
    assert isinstance(board.port, LoopbackPort) and board.port.name == "loopback"


def test_a_plugin_registers_through_the_entry_point_group(plugins, fake_module, monkeypatch):
    class VendorPort(LoopbackPort):
        pass
    fake_module("spm_vendor_board", VendorPort=VendorPort)
    plugins({"vendor": "spm_vendor_board:VendorPort", "sim": "spm_vendor_board:VendorPort"})
    monkeypatch.setattr(registry, "_warned", set())
    with pytest.warns(UserWarning, match="board plugin 'sim' .* is ignored"):
        assert load_port_class("vendor") is VendorPort
    assert load_port_class("sim") is SimPort          # a plugin cannot take a built-in name
    board = create_board(load_config(None, ["hal.board=vendor"]))
    assert board.port.name == "vendor"


def test_unknown_name_lists_the_known_ones(plugins):
    plugins({})
    with pytest.raises(StartupError, match=r"board 'nope': no such backend; known: .*sim"):
        load_port_class("nope")


def test_missing_dependency_names_the_backend_and_the_module(plugins, fake_module):
    plugins({"broken": "spm_missing_vendor_pkg.port:Port"})
    with pytest.raises(StartupError) as info:
        load_port_class("broken")
    text = str(info.value)
    assert "board 'broken'" in text and "'spm_missing_vendor_pkg'" in text


def test_failing_import_constructor_and_wrong_class(plugins, fake_module, monkeypatch):
    class Exploding(LoopbackPort):
        def __init__(self, config):
            raise OSError("no permission for /dev/dsp0")
    fake_module("spm_bad_board", Exploding=Exploding, NotAPort=object)
    plugins({"boom": "spm_bad_board:Exploding", "odd": "spm_bad_board:NotAPort",
             "gone": "spm_bad_board:Missing"})
    with pytest.raises(StartupError, match="board 'boom': constructing Exploding failed.*dsp0"):
        create_board(load_config(None, ["hal.board=boom"]))
    with pytest.raises(StartupError, match="board 'odd'.*not a hal.RawPort"):
        load_port_class("odd")
    with pytest.raises(StartupError, match="board 'gone'.*no attribute 'Missing'"):
        load_port_class("gone")


def test_module_class_path_without_registration():
    assert load_port_class("hal.loopback:LoopbackPort") is LoopbackPort


def test_open_failure_is_a_startup_error_naming_the_board(fake_module):
    class NoDevice(LoopbackPort):
        def open(self, t_ns):
            raise FileNotFoundError("/dev/dsp0")
    fake_module("spm_nodev", NoDevice=NoDevice)
    board = create_board(load_config(None, ["hal.board=spm_nodev:NoDevice"]))
    with pytest.raises(StartupError, match="board 'spm_nodev:NoDevice': open failed.*dsp0"):
        board.configure(0)


def test_sim_without_mujoco_names_the_missing_package(monkeypatch):
    for name in [m for m in sys.modules if m == "hal.sim._plant" or m.startswith("mujoco")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "mujoco", None)     # import mujoco -> ModuleNotFoundError
    board = create_board(load_config())
    with pytest.raises(StartupError, match="board 'sim': needs the Python package 'mujoco'"):
        board.configure(0)


def test_the_port_contract_is_abstract():
    with pytest.raises(TypeError):
        RawPort(load_config())
