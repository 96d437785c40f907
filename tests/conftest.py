"""Fixtures shared by the whole suite, and the pytester plugin for testing our own fixtures."""

from __future__ import annotations

from pathlib import Path

import pytest

from shared.config import Config, load_config
from shared.kinematics import Kinematics
from tests.leaks import no_leaks  # noqa: F401  (autouse: no test leaves processes or segments)

REPO = Path(__file__).resolve().parents[1]
pytest_plugins = ["pytester"]


@pytest.fixture(scope="session", autouse=True)
def _no_compile_notice_in_process():
    """spm's "compiling kernels" line goes to stderr at a command's first numba compile: on
    a new checkout that is whichever in-process test first needs a kernel's new signature,
    and its stderr is compared line by line. Silenced for the calls of ``main`` in this
    process; the commands the tests start as processes still say it (tests/pc_host/
    test_signals.py, scripts/bench_cold_start.py look for it)."""
    from pc_host.cli import _CompileNotice

    _CompileNotice.quiet = True
    yield
    _CompileNotice.quiet = False


@pytest.fixture(scope="session")
def repo_root() -> Path:
    """The checkout's top folder (configs/, scripts/, README.md)."""
    return REPO


@pytest.fixture(scope="session")
def config() -> Config:
    """The built-in default configuration."""
    return load_config()


@pytest.fixture(scope="session")
def kin(config: Config) -> Kinematics:
    return Kinematics(config.geometry)
