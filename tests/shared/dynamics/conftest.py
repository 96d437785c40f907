"""Fixtures of the dynamics tests: each test machine in turn, and the default one."""

from __future__ import annotations

import pytest

from shared.config import load_config
from tests.shared.dynamics.dyn_cases import MACHINES


@pytest.fixture(scope="session", params=sorted(MACHINES))
def machine(request):
    """Each test machine in turn (asymmetric, default)."""
    return load_config(overrides=MACHINES[request.param]).machine


@pytest.fixture(scope="session")
def default_machine():
    return load_config().machine
