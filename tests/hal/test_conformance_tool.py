"""The conformance tool as a driver's author meets it: one line for a board that does not
start, a deadline per test, the driver's own exception, counters preset through the board,
a warning for a plugin whose name is taken, no pytest, and a template of public names."""

from __future__ import annotations

import ast
import re
import signal
import time
import warnings
from importlib.metadata import EntryPoint
from pathlib import Path

import numpy as np
import pytest

import hal
import hal._registry as registry
import shared.config._boards as boards_table
from hal import Board, Command, Status
from hal.conformance.__main__ import NEEDS_PYTEST
from hal.conformance._deadline import SuiteTimeout, deadline
from hal.loopback import LoopbackPort
from shared.config import load_config
from tests.hal.conformance_mutants import BusTimeout, FlakyRead
from tests.hal.test_conformance_catches import LIMIT_S, REPO, _board, _run

# ---- a board that does not start: one line, exit 2 -------------------------------------
NOT_STARTING = {
    "CtorFails": r"constructing CtorFails failed: ValueError: address 'nowhere' is not a "
                 r"device path",
    "OpenFails": r"open failed: no answer from the board at /dev/dsp0",
    "OpenKeepsOutputs": r"after open the outputs are not at rest",
}


@pytest.mark.parametrize("mutant", sorted(NOT_STARTING))
def test_a_board_that_does_not_start_is_one_line_and_exit_2(mutant):
    done = _run(["-m", "hal.conformance", _board(mutant)], timeout_s=120)
    assert done.returncode == 2, done.stdout + done.stderr
    assert done.stdout == ""
    lines = done.stderr.splitlines()
    assert len(lines) == 1, done.stderr
    assert re.search(rf"^board '{re.escape(_board(mutant))}': .*{NOT_STARTING[mutant]}",
                     lines[0]), lines[0]


def test_a_board_whose_open_blocks_is_one_line_and_exit_2():
    done = _run(["-m", "hal.conformance", _board("OpenBlocks"), f"--test-timeout={LIMIT_S}"],
                timeout_s=120, warm=True)
    assert done.returncode == 2 and done.stdout == "", done.stdout + done.stderr
    assert re.fullmatch(rf"board '\S+OpenBlocks': construct and configure: no return within "
                        rf"{LIMIT_S} s, stopped here .* at \S+conformance_mutants\.py:\d+ in "
                        r"open\n", done.stderr), done.stderr


def test_an_unknown_board_or_a_bad_config_is_one_message_and_exit_2(tmp_path):
    done = _run(["-m", "hal.conformance", "no_such_board"], timeout_s=120)
    assert done.returncode == 2 and done.stdout == ""
    assert re.fullmatch(r"board 'no_such_board': no such backend; known: .*\n", done.stderr)
    config = tmp_path / "bad.toml"
    config.write_text("[hal.watchdog]\ntimeout_s = -1\n")
    done = _run(["-m", "hal.conformance", "loopback", "--config", str(config)], timeout_s=120)
    assert done.returncode == 2 and done.stdout == ""
    assert "hal.watchdog.timeout_s: found -1" in done.stderr and "Traceback" not in done.stderr


def test_under_pytest_a_board_that_does_not_start_fails_once():
    """Its first test fails with the one line (no traceback); every other test is skipped."""
    done = _run(["-m", "pytest", "hal/conformance/suite.py", "-p", "hal.conformance.plugin",
                 "-p", "no:cacheprovider", "-q", "-rfEs", "--board", _board("OpenFails"),
                 "--board", "loopback"], timeout_s=120)
    out = done.stdout + done.stderr
    assert done.returncode == 1
    summary = re.search(r"\b(\d+) passed, (\d+) skipped, 1 error\b", out)
    assert summary and int(summary[1]) == int(summary[2]) + 1, out[-3000:]   # loopback: all
    # Once in the report of the one failing test; pytest's short summary may repeat it (in
    # full where the CI variable is set, cut short elsewhere), so it is not counted.
    report = out.split("short test summary info")[0]
    assert report.count("no answer from the board at /dev/dsp0") == 1, report[-3000:]
    assert "Traceback" not in out and "def " not in out
    assert len(re.findall(r"not run: board '\S+OpenFails' cannot be constructed", out)) == \
        int(summary[2])


# ---- the deadline ----------------------------------------------------------------------
def test_the_deadline_stops_a_blocking_call_inside_the_board():
    """Board.read catches every Exception of a driver; the deadline's SuiteTimeout is not
    one, so it gets through, raised inside the driver's call. Then nothing is left armed."""
    class Blocks(LoopbackPort):
        block = False

        def read_inputs(self, t_ns, inputs):
            if self.block:
                time.sleep(60)
            return super().read_inputs(t_ns, inputs)

    config = load_config(None, ["hal.board=loopback"])
    board = Board(Blocks(config), config)
    board.configure(0)
    board.port.block = True
    before = signal.getsignal(signal.SIGALRM)
    started = time.monotonic()
    with pytest.raises(SuiteTimeout, match=r"^reading: no return within 0\.2 s") as caught:
        with deadline(0.2, "reading"):
            board.read(0, 1_000_000)
    assert time.monotonic() - started < 5.0
    assert caught.traceback[-2].name == "read_inputs"     # where the driver blocked
    assert signal.getsignal(signal.SIGALRM) is before
    assert signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)
    board.close()


def test_a_body_that_returns_in_time_is_not_disturbed():
    with deadline(5.0, "quick"):
        total = sum(range(1000))
    assert total == 499500 and signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)
    time.sleep(0.01)                  # nothing fires afterwards


# ---- the driver's own exception, failed calls counted ------------------------------------
def test_the_board_keeps_the_drivers_last_exception_and_counts_failed_calls():
    config = load_config(None, ["hal.board=loopback"])
    board = Board(FlakyRead(config), config)
    board.configure(0)
    assert board.port_failures == 0 and board.last_port_error is None
    board.activate()
    for i in range(1, 26):            # reads 2..26 (configure made the first): 10 and 20 fail
        board.read(i * 1_000_000, 1_000_000)
        board.write(i * 1_000_000, 1_000_000, Command())
    assert board.port_failures == 2
    exc = board.last_port_error
    assert isinstance(exc, BusTimeout) and str(exc) == "bus timeout on read 20"
    assert exc.__traceback__.tb_next.tb_frame.f_code.co_name == "read_inputs"
    board.close()


def test_a_failed_write_counts_too():
    class BadWrite(LoopbackPort):
        def write_outputs(self, t_ns, period_ns, dac_codes, amp_enable):
            raise OSError("DAC bus")

    config = load_config(None, ["hal.board=loopback"])
    board = Board(BadWrite(config), config)
    board.configure(0)
    assert board.write(0, 1_000_000, Command()) & Status.IO_ERROR
    assert board.port_failures == 1 and str(board.last_port_error) == "DAC bus"
    board.close()


# ---- counters preset through the board --------------------------------------------------
@pytest.mark.parametrize("name", ["loopback", "sim"])
def test_a_preset_keeps_the_leg_lengths_and_raises_no_encoder_fault(name):
    config = load_config(None, [f"hal.board={name}"])
    board = hal.create_board(config, timing="lockstep")
    board.configure(0)
    before = board.read(0, 1_000_000).leg_length_m.copy()
    counts = (1 << 24) - np.arange(1, 7)
    board.preset_counters(1_000_000, counts)
    fb = board.read(2_000_000, 1_000_000)
    assert np.all(np.abs(fb.raw_counts - counts) <= 1), fb.raw_counts
    assert np.allclose(fb.leg_length_m, before, atol=2 * config.machine.actuator.metres_per_count)
    assert fb.status == 0, Status(fb.status)
    board.close()


def test_a_port_without_preset_says_so():
    class Plain(LoopbackPort):
        preset_counters = hal.RawPort.preset_counters

    config = load_config(None, ["hal.board=loopback"])
    board = Board(Plain(config), config)
    board.configure(0)
    with pytest.raises(NotImplementedError, match="cannot preset its counters"):
        board.preset_counters(0, np.zeros(6, dtype=np.int64))
    board.close()


# ---- a plugin whose name is taken --------------------------------------------------------
def _entry_points(*pairs):
    eps = [EntryPoint(name, value, registry.ENTRY_POINT_GROUP) for name, value in pairs]
    return lambda group: [ep for ep in eps if ep.group == group]


def test_a_plugin_with_a_built_in_name_is_ignored_with_one_warning(monkeypatch):
    monkeypatch.setattr(registry, "_warned", set())
    monkeypatch.setattr(boards_table, "entry_points", _entry_points(
        ("sim", "evil_pkg.port:SimPort"), ("mine", "my_pkg.port:MyPort"),
        ("mine", "other_pkg.port:TheirPort")))
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        boards = hal.available_boards()
        hal.available_boards()
        hal.load_port_class("sim")
    assert boards["sim"] == registry.BUILTIN_BOARDS["sim"]
    assert boards["mine"] == "my_pkg.port:MyPort"
    messages = sorted(str(w.message) for w in seen)
    assert messages == [
        "board plugin 'mine' = 'other_pkg.port:TheirPort' (entry-point group "
        "'spm.hal.boards') is ignored: the name is another plugin's ('my_pkg.port:MyPort'); "
        "register it under another name",
        "board plugin 'sim' = 'evil_pkg.port:SimPort' (entry-point group 'spm.hal.boards') "
        f"is ignored: the name is a built-in board's ({registry.BUILTIN_BOARDS['sim']!r}); "
        "register it under another name"]


def test_plugins_with_names_of_their_own_are_not_warned_about(monkeypatch):
    monkeypatch.setattr(registry, "_warned", set())
    monkeypatch.setattr(boards_table, "entry_points", _entry_points(("mine", "my_pkg.port:P")))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert "mine" in hal.available_boards()


# ---- without pytest -------------------------------------------------------------------
def test_without_pytest_the_command_says_how_to_get_it():
    hide = ("import runpy, sys; sys.modules['pytest'] = None; "
            "sys.argv = ['hal.conformance', 'loopback']; "
            "runpy.run_module('hal.conformance', run_name='__main__')")
    done = _run(["-c", hide], timeout_s=120)
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr == f"python -m hal.conformance: {NEEDS_PYTEST}\n"
    assert NEEDS_PYTEST == "needs pytest: pip install 'stewart-emulator[test]'"
    assert re.search(r'^test = \["pytest', (REPO / "pyproject.toml").read_text(), re.M)


# ---- the template imports public names only ---------------------------------------------
GUIDE = REPO / "docs" / "writing-a-board-driver.md"


def _hal_imports(source: str, where: str) -> list[tuple[str, str, str]]:
    """(where, module, name) of every import from the hal package in ``source``."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] == "hal":
            found += [(where, node.module, a.name) for a in node.names]
        elif isinstance(node, ast.Import):
            found += [(where, a.name, "") for a in node.names if a.name.split(".")[0] == "hal"]
    return found


def _template_imports():
    blocks = re.findall(r"^```python\n(.*?)^```", GUIDE.read_text(), re.M | re.S)
    assert len(blocks) >= 3, "the guide's python blocks"
    found = [imp for i, block in enumerate(blocks) for imp in _hal_imports(block, f"block {i}")]
    found += _hal_imports((REPO / "hal" / "loopback.py").read_text(), "hal/loopback.py")
    return found


def test_the_driver_template_imports_only_public_hal_names():
    found = _template_imports()
    assert {w for w, _, _ in found} >= {"hal/loopback.py", "block 2"}
    private = [f for f in found if any(p.startswith("_") for p in f[1].split("."))
               or f[2].startswith("_")]
    assert not private, f"imports from private hal modules: {private}"
    missing = [f for f in found if f[1] == "hal" and f[2] not in hal.__all__]
    assert not missing, f"names the template imports but hal.__all__ lacks: {missing}"


def test_the_import_check_sees_a_private_module():
    assert _hal_imports("from hal._port import RawPort\nimport hal._board\n", "x") == [
        ("x", "hal._port", "RawPort"), ("x", "hal._board", "")]


def test_the_guide_template_compiles():
    for block in re.findall(r"^```python\n(.*?)^```", GUIDE.read_text(), re.M | re.S):
        compile(block, str(GUIDE), "exec")


def test_every_public_hal_name_exists():
    assert all(hasattr(hal, name) for name in hal.__all__)
    assert Path(hal.__file__).parent == REPO / "hal"
