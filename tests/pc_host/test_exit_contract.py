"""The exit-code contract of every ``spm`` command, one table: 0 done, 1 the job ran and
failed (a violation, a fault), 2 bad input (configuration, arguments, files), 130 a stop
signal (tests/pc_host/test_signals.py). In-process where the command refuses before
anything starts; the DSP process's own entry (``python -m dsp_node``) as a process."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from pc_host.cli import main
from tests.conftest import REPO

BAD_CONFIG = ["--set", "control.lambda_rad_s=-1"]       # out of its range: a ConfigError
INFEASIBLE = "ptp:z=500mm,T=1"                          # beyond the stroke: violations

CONTRACT = [
    # (argv, exit code, what stderr names)
    (["check", "paper"], 0, ""),
    (["config", "show"], 0, ""),
    (["check", INFEASIBLE], 1, "violation"),
    (["sim", "--trajectory", INFEASIBLE, "--out", "{tmp}/sim"], 1, "nothing was moved"),
    (["run", "--trajectory", INFEASIBLE, "--out", "{tmp}/run"], 1, "nothing was moved"),
    (["pc", "--trajectory", INFEASIBLE], 1, "violation"),
    *[([command, *BAD_CONFIG], 2, "control.lambda_rad_s")
      for command in ("dsp", "run", "sim", "pc", "monitor", "check paper", "config show")],
    (["dsp", "--nosuch"], 2, "--nosuch"),
    (["run", "--trajectory", "nosuch"], 2, "nosuch"),
    (["nosuch"], 2, "nosuch"),
    (["check", "{tmp}/missing.csv"], 2, "missing.csv"),
]


@pytest.mark.parametrize("argv,code,named", CONTRACT, ids=[" ".join(a) for a, _, _ in CONTRACT])
def test_every_command_exits_by_the_contract(tmp_path, capsys, argv, code, named):
    argv = [w.format(tmp=tmp_path) for a in argv for w in a.split(" ") if w]
    assert main(argv) == code
    err = capsys.readouterr().err
    assert named in err and "Traceback" not in err
    assert not (tmp_path / "sim").exists() and not (tmp_path / "run").exists()


def test_the_dsp_process_itself_exits_2_on_a_bad_configuration():
    """``python -m dsp_node``, as spm run's launcher starts it: bad input is 2, not 1."""
    proc = subprocess.run([sys.executable, "-m", "dsp_node", *BAD_CONFIG], cwd=REPO,
                          env={**os.environ, "PYTHONPATH": str(REPO)}, capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert "control.lambda_rad_s" in proc.stderr and "ready" not in proc.stderr
