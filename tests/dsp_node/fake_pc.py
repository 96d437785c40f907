"""A minimal PC for the process tests: attach to the DSP's segment, beat, ARM, and wait to
be killed. ``python -m tests.dsp_node.fake_pc INSTANCE``; prints "armed" once the DSP is
ARMED. A DSP in FAULT (e.g. a board fault) is reset with STOP first, as a PC that finds a
FAULT may do (docs/servo.md)."""

from __future__ import annotations

import sys
import time

from shared.clock import now_ns
from shared.config import load_config
from shared.dpram import Command, Dpram, Side
from shared.servo_states import ServoState


def main(instance: str) -> int:
    cfg = load_config(overrides=[f'dpram.instance="{instance}"']).dpram
    pc = Dpram.attach(cfg, Side.PC)
    armed = False
    end = time.monotonic() + 60                  # bounded even if nobody kills it
    while time.monotonic() < end:
        pc.beat(now_ns())
        state = pc.peer_state()
        if not armed:
            if state == ServoState.ARMED:
                print("armed", flush=True)
                armed = True
            elif state == ServoState.FAULT:
                pc.post_command(Command.STOP)
            elif state == ServoState.IDLE:
                pc.post_command(Command.ARM)
        time.sleep(0.05)
    pc.close()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
