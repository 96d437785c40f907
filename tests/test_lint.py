"""The tree is lint-clean (ruff, with the settings in pyproject.toml): a leftover blank line,
an unused import or an unsorted import block fails the suite, not only a reviewer's eye."""

from __future__ import annotations

import importlib.util
import subprocess
import sys

import pytest


def test_ruff_finds_nothing(repo_root):
    if importlib.util.find_spec("ruff") is None:
        pytest.fail("ruff is not installed: pip install -e '.[test]' brings it")
    done = subprocess.run([sys.executable, "-m", "ruff", "check", "--no-cache", "."],
                          cwd=repo_root, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr
