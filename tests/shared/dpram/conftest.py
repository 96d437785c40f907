"""Fixtures of the DPRAM tests: a fresh instance name per test, removed even when it fails."""

from __future__ import annotations

import itertools
import os

import pytest

from shared.config._dpram import DpramConfig
from shared.dpram import segment_path

_counter = itertools.count()


@pytest.fixture
def instance():
    """An instance name no other test or run uses; its segment and bell go after the test."""
    name = f"test-{os.getpid()}-{next(_counter)}"
    yield name
    for path in (segment_path(name), segment_path(name) + ".bell"):
        if os.path.lexists(path):
            os.unlink(path)


@pytest.fixture
def cfg(instance) -> DpramConfig:
    """A small DPRAM: 8 FIFO entries, 64 telemetry records, 8 read attempts."""
    return DpramConfig(instance=instance, fifo_capacity=8, telemetry_capacity=64,
                       heartbeat_timeout_s=1.0, read_retries=8)
