"""The DSP side starts without numba: hal (every module) and the config load numpy only.

numba costs about 0.15 s and 65 MB at import (``import hal``: 0.28 s and 96 MB with it, 0.13 s
and 29 MB without); the DSP process pays for what hal imports, so the board's homing lengths
and the simulated plant take their geometry from shared.geometry.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

# Every hal module, then a simulated board configured and driven for one cycle: the whole
# start-up of a DSP process on the default board.
_PROBE = textwrap.dedent("""
    import importlib, pkgutil, sys
    import hal, hal.loopback, hal.sim
    for info in pkgutil.walk_packages(hal.__path__, "hal."):
        importlib.import_module(info.name)
    from hal import Command, create_board
    from shared.config import load_config
    board = create_board(load_config())
    board.configure(0)
    board.read(0, 1_000_000)
    board.write(0, 1_000_000, Command())
    board.close()
    print(" ".join(m for m in ("numba", "llvmlite") if m in sys.modules))
""")


def test_hal_and_a_sim_board_run_without_numba(repo_root):
    out = subprocess.run([sys.executable, "-c", _PROBE], cwd=repo_root, capture_output=True,
                         text=True, timeout=120, env={**os.environ, "PYTHONPATH": str(repo_root)})
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "", f"loaded: {out.stdout.strip()}, expected neither"
