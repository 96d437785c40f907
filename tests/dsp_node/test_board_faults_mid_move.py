"""The board's own faults mid-move (issue 17's fault suite: encoder jump, amplifier fault), in
lock-step on the simulated board, by the harness of the motion supervision's injected faults
(``test_motion_supervision._injected``): FAULT naming the board's bit within a tick or two of
the injection, the amplifiers off from then on, the true legs within 3 mm of where they were."""

from __future__ import annotations

import numpy as np
import pytest

from shared.servo_states import Fault, ServoState
from tests.dsp_node.test_motion_supervision import _injected

AT = 20 + 125                # the move's fastest point (it starts at RUN, tick 20; 250 ticks)
DETECT_TICKS = 2             # the board flags it on the read of its tick: that tick or the next


@pytest.mark.parametrize("overrides, fault", [
    (["plant.faults.encoder_jump.enabled=true"], Fault.ENCODER),
    (["plant.faults.amplifier.enabled=true"], Fault.AMPLIFIER),
])
def test_a_board_fault_mid_move_is_named_and_cuts_the_drives_at_once(config, overrides, fault):
    trace = _injected(overrides, AT, config)
    fb = trace["feedback"]
    assert (fb["state"][:AT] == ServoState.RUNNING).sum() > 100        # tracked up to it
    assert not (fb["faults"][:AT].astype(np.int64) & int(fault)).any()
    faulted = np.flatnonzero(fb["state"] == ServoState.FAULT)
    assert faulted.size, Fault(int(fb["faults"][-1]))
    first = int(faulted[0])
    assert AT <= first <= AT + DETECT_TICKS
    assert int(fb["faults"][first]) & int(fault), Fault(int(fb["faults"][first]))
    assert (fb["state"][first:] == ServoState.FAULT).all()             # latched
    assert not fb["u_n"][first:].any()                                 # drives off, held so
    moved = np.abs(trace["true_l_m"][AT:] - trace["true_l_m"][AT]).max()
    assert moved <= 3e-3
