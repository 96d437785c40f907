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
    # After it only the DSP's start model (in-process in a lock-step run; spm run's DSP
    # loads it in its own process, compiled by the warm-up child: DSP_KERNELS).
    assert after in ([], ["shared.dynamics._assemble.call_mvg"])


def test_the_table_names_entry_points_that_exist_and_the_warm_up_checks_them():
    import importlib

    every = {(rel[:-3].replace("/", "."), name) for rel, names in _warm.PC_KERNELS
             for name in names}
    for entries in _warm.PC_ENTRIES.values():
        assert set(entries) <= every
    for module, name in every:
        assert hasattr(importlib.import_module(module), name), (module, name)
    assert ("shared/dynamics/_assemble.py", ("call_mvg",)) in _warm.DSP_KERNELS
