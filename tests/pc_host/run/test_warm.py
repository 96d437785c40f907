"""pc_host.run._warm: a command's PC side loads its kernels' entry points before it creates
anything (``PC_ENTRIES``), and none after: on a new checkout a compile inside the run would
be seconds with the DSP attached, and a stop signal then ends the process mid-run."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from pc_host.run import _warm

REPO = Path(__file__).resolve().parents[3]

# A fresh process: the table loaded as the CLI's entry does, then a whole lock-step run
# (plan, checks, cycle, DSP step, report) through main; the entry points loaded meanwhile.
_PROBE = """
import json
import sys
from pc_host.run import _warm
from pc_host.cli import main
from shared.numba_cache import compiled_signatures

def loaded():
    return {k for k, n in compiled_signatures().items() if ".call_" in k and n}

_warm.load_pc("sim")
before = loaded()
code = main(["sim", "--trajectory", "ptp:z=5mm,T=0.5", "--out", sys.argv[1],
             "--set", "host.settle_s=0.1"])
print(json.dumps([code, sorted(before), sorted(loaded() - before)]))
"""


def test_a_run_loads_no_entry_point_of_the_pc_after_its_table(tmp_path):
    done = subprocess.run([sys.executable, "-c", _PROBE, str(tmp_path / "sim")], cwd=REPO,
                          capture_output=True, text=True, timeout=110)
    assert done.returncode == 0, done.stderr
    code, before, after = json.loads(done.stdout.strip().splitlines()[-1])
    assert code == 0, done.stdout + done.stderr
    listed = {f"{module}.{name}" for module, name in _warm.PC_ENTRIES["sim"]}
    assert before == sorted(listed)
    assert after == []      # the DSP's start model too is the cycle (in-process here)


def test_the_table_names_entry_points_that_exist_and_the_warm_up_checks_them():
    import importlib

    every = {(rel[:-3].replace("/", "."), name) for rel, names in _warm.PC_KERNELS
             for name in names}
    for entries in _warm.PC_ENTRIES.values():
        assert set(entries) <= every
    for module, name in every:
        assert hasattr(importlib.import_module(module), name), (module, name)
    for command, entries in _warm.CHILD_ENTRIES.items():
        assert command in _warm.COMMANDS and set(entries) <= every


def test_the_child_is_told_its_share_and_the_pc_loads_it_after_the_child(monkeypatch):
    calls = []

    class Child:
        def wait(self, timeout_s):
            calls.append("wait")
            return 0

        def poll(self):
            return 0

    monkeypatch.setattr(_warm, "needed", lambda: True)
    monkeypatch.setattr(_warm.subprocess, "Popen", lambda argv, **kw: calls.append(argv)
                        or Child())
    monkeypatch.setattr("shared.numba_cache.load", lambda d: calls.append(d.__name__))
    try:
        _warm.start("run")
        _warm.load_pc("run")
    finally:
        _warm._child = None
    argv = calls[0]
    shares = [f"{m}:{n}" for m, n in _warm.CHILD_ENTRIES["run"]]
    assert argv[argv.index("--load") + 1:] == shares
    names = [n for _, n in _warm.PC_ENTRIES["run"]]
    theirs = [n for _, n in _warm.CHILD_ENTRIES["run"]]
    assert calls[1:] == [n for n in names if n not in theirs] + ["wait"] + theirs


def test_with_no_child_the_pc_loads_its_whole_table_itself(monkeypatch):
    loaded = []
    monkeypatch.setattr("shared.numba_cache.load", lambda d: loaded.append(d.__name__))
    assert _warm._child is None
    _warm.load_pc("run")
    assert loaded == [n for _, n in _warm.PC_ENTRIES["run"]]
    loaded.clear()
    _warm.load_pc("check")
    assert loaded == []
