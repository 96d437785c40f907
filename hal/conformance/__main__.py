"""``python -m hal.conformance NAME [--config FILE] [--timing realtime|lockstep] [pytest
options]``: run the board conformance suite against backend NAME (or a ``module:Class``
path). ``--config=FILE`` and ``--timing=T`` work too."""

from __future__ import annotations

import sys
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    import pytest

    args = list(sys.argv[1:] if argv is None else argv)
    if not args or args[0].startswith("-"):
        print(__doc__.strip(), file=sys.stderr)
        return 2
    name, rest = args[0], args[1:]
    from hal import load_port_class
    from shared.errors import StartupError
    try:
        load_port_class(name)
    except StartupError as exc:
        print(exc, file=sys.stderr)
        return 2
    return int(pytest.main(pytest_args(name, rest)))


def pytest_args(name: str, rest: list[str]) -> list[str]:
    """pytest's arguments for board ``name``; ``--config`` and ``--timing`` (either form)
    become the plugin's ``--board-config`` and ``--board-timing``, the rest goes to pytest
    as it is."""
    passed = []
    for arg in rest:
        for ours in ("--config", "--timing"):
            if arg == ours or arg.startswith(ours + "="):
                arg = "--board-" + arg[2:]
        passed.append(arg)
    suite = Path(__file__).with_name("suite.py")
    return [str(suite), "-p", "hal.conformance.plugin", "--board", name,
            "-p", "no:cacheprovider", *passed]


if __name__ == "__main__":
    sys.exit(main())
