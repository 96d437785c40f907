"""Fixtures of the scripts' tests: a script of scripts/ loaded as a module."""

from __future__ import annotations

import contextlib
import importlib.util
import sys


@contextlib.contextmanager
def script_module(path):
    """The script at ``path`` loaded as a module named after it, registered in sys.modules
    while in use (its dataclasses look themselves up there), removed after."""
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    try:
        spec.loader.exec_module(module)
        yield module
    finally:
        del sys.modules[spec.name]
