"""The installed package's version: what ``spm --version`` prints and every run folder
records."""

from __future__ import annotations

from importlib import metadata

PACKAGE = "stewart-emulator"       # the distribution name of pyproject.toml


def software_version(missing: str = "unknown") -> str:
    """The installed version of the package, or ``missing`` when it is run from a checkout
    that was never installed."""
    try:
        return metadata.version(PACKAGE)
    except metadata.PackageNotFoundError:
        return missing
