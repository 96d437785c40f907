"""Fixtures shared by the whole suite."""

from __future__ import annotations

from pathlib import Path

import pytest

from shared.config import Config, load_config
from shared.kinematics import Kinematics

REPO = Path(__file__).resolve().parents[1]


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
