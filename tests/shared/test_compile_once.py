"""What a run compiles on a new checkout, each function once: a function that two callers
hand different types (an array's layout, a read-only array, a literal) compiles once for
each, its time added to the cold start (supervise_motion, _finish and outside_or_rate for C
and A arrays, legs_into for read-only and writable poses: about 2.5 s of CPU, issue 17)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]

# A fresh process on an empty NUMBA_CACHE_DIR: the DSP's kernels as its warm-up loads them
# (dsp_node._process.warm_kernels, the servo tick built), the PC's entry points spm run
# loads (pc_host.run._warm); numba's compile events by function and argument types.
_PROBE = r"""
import collections, importlib, json
from numba.core import event
seen = collections.defaultdict(list)
class Count(event.Listener):
    def on_start(self, ev):
        d = ev.data["dispatcher"]
        seen[f"{d.py_func.__module__}.{d.py_func.__qualname__}"].append(str(ev.data["args"]))
    def on_end(self, ev):
        pass
event.register("numba:compile", Count())
import shared._hdr_kernels
from dsp_node._kernels import warm
from hal._kernels import warm as board_warm
from shared.numba_cache import load
warm()
board_warm()
from pc_host.run._warm import _RUN
for module, name in _RUN:
    load(getattr(importlib.import_module(module), name))
from dsp_node._servo import ServoCore
from shared.config import load_config
ServoCore(load_config())
print(json.dumps(seen))
"""
_OURS = ("shared.", "dsp_node.", "hal.", "pc_host.")


@pytest.mark.slow
@pytest.mark.timeout(900)    # a cold compile of both sides: 140 s at load 5
def test_a_cold_start_compiles_each_function_once(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(REPO), "NUMBA_CACHE_DIR": str(tmp_path / "nc")}
    done = subprocess.run([sys.executable, "-c", _PROBE], cwd=REPO, env=env,
                          capture_output=True, text=True, timeout=850)
    assert done.returncode == 0, done.stderr[-2000:]
    seen = json.loads(done.stdout.strip().splitlines()[-1])
    ours = {name: sigs for name, sigs in seen.items() if name.startswith(_OURS)}
    assert "dsp_node._kernels.servo_tick" in ours, sorted(ours)       # it did compile
    twice = {name: sigs for name, sigs in ours.items() if len(sigs) > 1}
    assert not twice, json.dumps(twice, indent=1)[:3000]
