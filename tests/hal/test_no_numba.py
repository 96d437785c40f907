"""``import hal`` (every module) loads numpy only; numba comes with the first Board.

numba costs about 0.15 s and 65 MB at import; a process that imports hal to list boards, read
a config or check a driver does not need it. The board's device logic is compiled
(hal._kernels), so building a Board loads it, from numba's cache: the DSP process builds its
board before warm-up, never inside the loop. The board's homing lengths and the simulated
plant take their geometry from shared.geometry (numpy).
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
        if info.name not in ("hal._kernels", "hal._loopback_kernels"):   # the compiled ones
            importlib.import_module(info.name)
    from hal import Command, create_board
    from shared.config import load_config
    config = load_config()
    print(" ".join(m for m in ("numba", "llvmlite", "hal._kernels", "hal._loopback_kernels")
                   if m in sys.modules))
    board = create_board(config)
    board.configure(0)
    board.read(0, 1_000_000)
    board.write(0, 1_000_000, Command())
    board.close()
    print(" ".join(m for m in ("numba", "hal._kernels") if m in sys.modules))
""")


def test_hal_loads_no_numba_until_a_board_is_built(repo_root):
    out = subprocess.run([sys.executable, "-c", _PROBE], cwd=repo_root, capture_output=True,
                         text=True, timeout=120, env={**os.environ, "PYTHONPATH": str(repo_root)})
    assert out.returncode == 0, out.stderr
    assert out.stdout.splitlines() == ["", "numba hal._kernels"], out.stdout
