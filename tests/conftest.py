"""Fixtures shared by the whole suite, and the pytester plugin for testing our own fixtures."""

from __future__ import annotations

from pathlib import Path

import pytest

from shared.config import Config, load_config
from shared.kinematics import Kinematics
from tests.leaks import no_leaks  # noqa: F401  (autouse: no test leaves processes or segments)

REPO = Path(__file__).resolve().parents[1]
pytest_plugins = ["pytester"]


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
