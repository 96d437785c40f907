"""``python -m hal.conformance NAME [--config FILE] [pytest options]``: run the suite."""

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
    if "--config" in rest:
        rest[rest.index("--config")] = "--board-config"
    suite = Path(__file__).with_name("suite.py")
    return int(pytest.main([str(suite), "-p", "hal.conformance.plugin", "--board", name,
                            "-p", "no:cacheprovider", *rest]))


if __name__ == "__main__":
    sys.exit(main())
