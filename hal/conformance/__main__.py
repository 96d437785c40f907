"""``python -m hal.conformance NAME [--config FILE] [--timing realtime|lockstep]
[--test-timeout S] [pytest options]``: run the board conformance suite against backend NAME
(or a ``module:Class`` path). ``--config=FILE``, ``--timing=T`` and ``--test-timeout=S``
work too.

Exit codes: pytest's (0 all passed, 1 a test failed, ...), and 2 with one line on stderr
when the suite cannot run: no pytest, no NAME, a NAME that is neither a backend nor
``module:Class``, or a board that cannot be constructed or configured. ``--help``: this text,
exit 0.
"""

from __future__ import annotations

import sys
from pathlib import Path

NEEDS_PYTEST = "needs pytest: pip install 'stewart-emulator[test]'"
_OURS = {"--config": "--board-config", "--timing": "--board-timing",
         "--test-timeout": "--board-test-timeout"}


def main(argv: list[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if args and args[0] in ("-h", "--help"):       # asked for: stdout, exit 0
        print(__doc__.strip())
        return 0
    if not args or args[0].startswith("-"):
        print(__doc__.strip(), file=sys.stderr)
        return 2
    try:
        import pytest
    except ModuleNotFoundError:
        print(f"python -m hal.conformance: {NEEDS_PYTEST}", file=sys.stderr)
        return 2
    name, rest = args[0], args[1:]
    passed = pytest_args(name, rest)
    problem = _startup_check(name, _option(passed, "--board-config"),
                             _option(passed, "--board-timing"),
                             _option(passed, "--board-test-timeout"))
    if problem is not None:
        print(problem, file=sys.stderr)
        return 2
    return int(pytest.main(passed))


def _startup_check(name: str, config: str | None, timing: str | None,
                   timeout: str | None) -> str | None:
    """The board's startup problem, one message, under the suite's per-test deadline."""
    from hal.conformance._deadline import DEFAULT_TIMEOUT_S, SuiteTimeout, deadline, raised_at
    from hal.conformance._startup import startup_problem
    try:
        seconds = DEFAULT_TIMEOUT_S if timeout is None else float(timeout)
    except ValueError:
        return f"--test-timeout: found {timeout!r}, expected seconds (a number)"
    try:
        with deadline(seconds, f"board {name!r}: construct and configure"):
            return startup_problem(name, config, timing)
    except SuiteTimeout as exc:
        return f"{exc}{raised_at(exc)}"


def _option(args: list[str], option: str) -> str | None:
    """The value of ``option`` in pytest arguments (either form), else None; the last wins."""
    found = None
    for i, arg in enumerate(args):
        if arg == option and i + 1 < len(args):
            found = args[i + 1]
        elif arg.startswith(option + "="):
            found = arg.partition("=")[2]
    return found


def pytest_args(name: str, rest: list[str]) -> list[str]:
    """pytest's arguments for board ``name``; ``--config``, ``--timing`` and
    ``--test-timeout`` (either form) become the plugin's ``--board-config``,
    ``--board-timing`` and ``--board-test-timeout``, the rest goes to pytest as it is."""
    passed = []
    for arg in rest:
        for ours, theirs in _OURS.items():
            if arg == ours or arg.startswith(ours + "="):
                arg = theirs + arg[len(ours):]
        passed.append(arg)
    suite = Path(__file__).with_name("suite.py")
    return [str(suite), "-p", "hal.conformance.plugin", "--board", name,
            "-p", "no:cacheprovider", *passed]


if __name__ == "__main__":
    sys.exit(main())
