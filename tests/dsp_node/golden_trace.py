"""The servo's lock-step golden trace: 400 ticks of the default machine on the simulated
board (arm at tick 2, run at 20, a 250 ms min-jerk move of 20 mm up and 30 mrad of yaw, the
PC's model 3 ticks late, FIFO underflow and HOLD at the end), as TELEMETRY records.

Regenerate it (after a deliberate change of the servo's behaviour; say why in the commit):

    PYTHONPATH=$PWD .venv/bin/python -m tests.dsp_node.golden_trace
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from shared.config import load_config
from shared.records import LAYOUT_VERSION
from tests.dsp_node.lockstep import run

GOLDEN = Path(__file__).with_name("golden") / "servo_lockstep.npz"


def generate(config=None) -> np.ndarray:
    return run(config or load_config(), n_ticks=400, move_ticks=250, arm_at=2, run_at=20,
               delay_ticks=3)


def main() -> None:
    trace = generate()
    GOLDEN.parent.mkdir(exist_ok=True)
    np.savez_compressed(GOLDEN, telemetry=trace, layout_version=LAYOUT_VERSION)
    print(f"wrote {GOLDEN} ({len(trace)} ticks)")


if __name__ == "__main__":
    main()
