"""The conformance suite against broken boards (tests/hal/conformance_mutants.py): each
defect fails exactly the test meant for it, a correct board passes, on a virtual and a wall
clock; a driver that blocks fails its test, not the run."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from tests.hal.conformance_mutants import BLOCKING, EXPECTED_FAILURES

# Mutants whose defect shows in more tests than the one meant for it.
ALSO_FAILS = {"EnableIgnored": {"test_active_board_quantises_forces_to_the_dac",
                                "test_deactivate_and_close_drive_zero"}}

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]


def _board(name: str) -> str:
    return name if ":" in name else f"tests.hal.conformance_mutants:{name}"


# The per-test limit of the tests below whose deadline must fire inside a blocked call: far
# beyond what the suite's tests and a board's construction take on a loaded VM once the
# kernels are imported (well under 0.1 s each with the loopback), and beyond its stalls.
LIMIT_S = 5
# A child's start-up is not a call that blocks: the compiled kernels (hal._kernels, numba:
# 4.0-5.6 s measured at load 7 on this 2-core VM, a fraction of a second alone) are imported
# before the module runs, outside every limit (a 1 s limit fired while the child imported).
_WARM = ("import runpy, sys, hal._kernels; "
         "runpy.run_module(sys.argv.pop(1), run_name='__main__', alter_sys=True)")


def _run(args: list[str], timeout_s: float = 300, warm: bool = False
         ) -> subprocess.CompletedProcess:
    """``python ARGS`` in the repo; ``warm``: ARGS is ``["-m", MODULE, ...]``, run with the
    kernels imported first (see _WARM)."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO), str(HERE)]))
    if warm:
        assert args[0] == "-m", args
        args = ["-c", _WARM, *args[1:]]
    return subprocess.run([sys.executable, *args], cwd=REPO, env=env, capture_output=True,
                          text=True, timeout=timeout_s)


def _failed(output: str) -> dict[str, set[str]]:
    """board -> the suite tests that failed or errored for it (pytest's -ra summary)."""
    found: dict[str, set[str]] = {}
    for test, board in re.findall(r"^(?:FAILED|ERROR) \S*::(\w+)\[([^\]]+)\]", output, re.M):
        found.setdefault(board, set()).add(test)
    return found


# The whole suite against every mutant board in one child: over 120 s at load 15 on this
# 2-core VM, the suite's per-test limit, which the first test using the fixture paid (every
# test using it then errored). Its bound is the child's timeout; its users are allowed that.
SUITE_RUN_S = 300


@pytest.fixture(scope="module")
def virtual_clock_run():
    boards = [arg for name in EXPECTED_FAILURES for arg in ("--board", _board(name))]
    done = _run(["-m", "pytest", "hal/conformance/suite.py", "-p", "hal.conformance.plugin",
                 "-p", "no:cacheprovider", "-q", "-rfEs", *boards], timeout_s=SUITE_RUN_S)
    return done.stdout + done.stderr


@pytest.mark.parametrize("mutant", sorted(EXPECTED_FAILURES))
@pytest.mark.slow
@pytest.mark.timeout(SUITE_RUN_S + 60)
def test_the_suite_catches_each_defect(virtual_clock_run, mutant):
    board = _board(mutant)
    failed = _failed(virtual_clock_run).get(board, set())
    expected = EXPECTED_FAILURES[mutant]
    lines = "\n".join(line for line in virtual_clock_run.splitlines() if board in line)
    if expected is None:
        assert not failed, lines
    else:
        assert failed == {expected} | ALSO_FAILS.get(mutant, set()), \
            f"{board}: the suite failed {sorted(failed)}\n{lines}"


@pytest.mark.slow
@pytest.mark.timeout(SUITE_RUN_S + 60)
def test_the_drivers_own_exception_is_shown(virtual_clock_run):
    """Behind Status.IO_ERROR: the driver's exception, its message and where it was raised."""
    assert re.search(r"30 read_inputs/write_outputs call\(s\) failed; the last raised "
                     r"BusTimeout: bus timeout on read 300 at \S*conformance_mutants\.py:\d+ "
                     r"in read_inputs", virtual_clock_run), virtual_clock_run[-3000:]
    assert re.search(r"30 read_inputs/write_outputs call\(s\) failed, none raised "
                     r"\(returned False; io_error set\)", virtual_clock_run)


@pytest.mark.slow
@pytest.mark.timeout(SUITE_RUN_S + 60)
def test_a_board_that_cannot_preset_its_counters_is_not_verified(virtual_clock_run):
    assert re.search(r"SKIPPED \[1\] \S+: not verified: the 24-bit counters \(board "
                     r"'tests.hal.conformance_mutants:NoPreset' cannot preset its counters",
                     virtual_clock_run), virtual_clock_run[-3000:]


@pytest.mark.parametrize("mutant", sorted(BLOCKING))
def test_a_blocking_driver_fails_its_test_and_the_run_goes_on(mutant):
    """The read that blocks for an hour is stopped by the deadline, inside the driver
    (the traceback shows the sleep), and the tests after it run."""
    done = _run(["-m", "pytest", "hal/conformance/suite.py", "-p", "hal.conformance.plugin",
                 "-p", "no:cacheprovider", "-q", "--board", _board(mutant),
                 "--board-test-timeout", str(LIMIT_S)], timeout_s=120, warm=True)
    out = done.stdout + done.stderr
    assert _failed(out) == {_board(mutant): {BLOCKING[mutant]}}, out[-3000:]
    assert "SuiteTimeout: " in out and f"no return within {LIMIT_S} s" in out
    assert re.search(r">\s+time\.sleep\(3600\)\n.*SuiteTimeout: .*\n.*\n"
                     r"tests/hal/conformance_mutants\.py:\d+: SuiteTimeout", out), out[-3000:]
    assert re.search(r"\b1 failed, \d+ passed\b", out)


def test_a_driver_that_swallows_the_timeout_ends_the_run_with_its_stack():
    """A call that does not return even to the signal: as long again later the process
    ends, exit code 1, with every thread's stack on stderr (faulthandler)."""
    done = _run(["-m", "hal.conformance", _board("BlocksHard"), "--test-timeout",
                 str(LIMIT_S), "-q"], timeout_s=120, warm=True)
    assert done.returncode == 1, (done.stdout + done.stderr)[-3000:]
    hard = f"0:00:{2 * LIMIT_S:02d}"
    assert re.search(rf"Timeout \({hard}(\.0+)?\)!", done.stderr), done.stderr[-3000:]
    assert re.search(r"conformance_mutants\.py\", line \d+ in read_inputs", done.stderr)


def test_a_correct_board_passes_on_the_wall_clock(tmp_path):
    """Real sleeps; a timeout long enough for this VM's stalls (the suite steps aside from
    "no bite" checks when a gap exceeded it anyway). The --config=FILE form, too."""
    config = tmp_path / "wall.toml"
    config.write_text("[hal.watchdog]\ntimeout_s = 0.5\n")
    done = _run(["-m", "hal.conformance", _board("WallLoopback"), f"--config={config}", "-q"])
    assert done.returncode == 0, (done.stdout + done.stderr)[-3000:]
    assert re.search(r"\b\d+ passed\b", done.stdout)


def test_the_command_takes_both_forms_of_config_and_timing():
    from hal.conformance.__main__ import pytest_args
    for given in (["--config", "m.toml"], ["--config=m.toml"], ["--timing", "realtime"],
                  ["--timing=lockstep"]):
        args = pytest_args("sim", [*given, "-x"])
        assert " ".join(args).endswith("--board sim -p no:cacheprovider " +
                                       " ".join(a.replace("--config", "--board-config")
                                                .replace("--timing", "--board-timing")
                                                for a in given) + " -x")


@pytest.mark.parametrize("given", [["--timing", "realtime"], ["--timing=realtime"]])
def test_the_simulated_board_passes_in_realtime_timing(given):
    done = _run(["-m", "hal.conformance", "sim", *given, "-q"])
    assert done.returncode == 0, (done.stdout + done.stderr)[-3000:]
    assert re.search(r"\b\d+ passed\b", done.stdout)


def test_the_timing_reaches_the_board(tmp_path):
    """The suite's board runs in the timing matching its clock (virtual: lockstep, wall:
    realtime), or in the one --board-timing asks for."""
    probe = tmp_path / "test_probe.py"
    probe.write_text("def test_probe(board, board_name):\n"
                     "    print(f'TIMING {board_name} {board.port.timing}')\n")
    found = set()
    for extra in ([], ["--board-timing", "realtime"]):
        done = _run(["-m", "pytest", str(probe), "-p", "hal.conformance.plugin", "-s", "-q",
                     "-p", "no:cacheprovider", "--board", "sim", "--board",
                     _board("WallLoopback"), *extra])
        assert done.returncode == 0, (done.stdout + done.stderr)[-3000:]
        found |= {(len(extra), *m) for m in re.findall(r"TIMING (\S+) (\w+)", done.stdout)}
    assert found == {(0, "sim", "lockstep"), (0, _board("WallLoopback"), "realtime"),
                     (2, "sim", "realtime"), (2, _board("WallLoopback"), "realtime")}


def test_the_suite_cycles_at_the_configured_period(tmp_path):
    """A 0.25 ms servo period with a 0.5 ms watchdog (the shortest the config allows): the
    suite's cycles at 1 ms would bite it."""
    config = tmp_path / "fast.toml"
    config.write_text("[dsp]\nperiod_ns = 250000\n[hal.watchdog]\ntimeout_s = 0.0005\n")
    done = _run(["-m", "hal.conformance", "loopback", "--config", str(config), "-q"])
    assert done.returncode == 0, (done.stdout + done.stderr)[-3000:]
    assert re.search(r"\b17 passed\b", done.stdout)
