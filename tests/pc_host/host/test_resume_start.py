"""A HOLD's resume enters its rejoin at its start however long the planning took (the fault
suite's PC stalls: the DSP, refusing every setpoint stamped for a tick it already served,
entered a rejoin planned 30 ms before at 40 mm/s, a 250-580 N force step): the rejoin's first
setpoint is stamped for the tick after the DSP's latest when the RUN is posted, not after the
feedback the plan started from."""

from __future__ import annotations

import os
import time

import numpy as np

from pc_host.host import PcHost, _host
from pc_host.trajectory import load_trajectory
from shared.config import load_config
from shared.dpram import Command
from shared.servo_states import Fault, ServoState
from tests.pc_host.host.fake_dsp import FakeDsp

START = np.array([0.003, -0.002, 0.001, 0.0, 0.01, -0.01])
PLAN_S = 0.1                # the rejoin's planning made this slow (a loaded machine's)
SLACK_TICKS = 20            # ticks this test's own thread may lose between the read and RUN


def test_a_slow_rejoin_plan_is_stamped_from_the_dsps_tick_at_the_run(monkeypatch):
    config = load_config(None, [f"dpram.instance='pct-rejoin-{os.getpid()}'",
                                "host.settle_s=0.05"])
    feasible = _host.require_feasible

    def slow(config, plan, what, **kw):
        if what == "the rejoin after HOLD":
            time.sleep(PLAN_S)
        return feasible(config, plan, what, **kw)
    monkeypatch.setattr(_host, "require_feasible", slow)
    with FakeDsp(config, start_pose=START, fault_at_run_tick=300, go_to=ServoState.HOLD,
                 fault_word=int(Fault.FIFO_UNDERFLOW)) as dsp:
        host = PcHost(config, load_trajectory("ptp:x=5mm,T=0.6"))
        runs: list[int] = []
        command = host.command

        def posted(cmd, *a, **kw):
            if cmd == Command.RUN:
                runs.append(max(dsp.feedback, default=-1))     # the DSP's latest tick then
            return command(cmd, *a, **kw)
        host.command = posted
        report = host.run()
    assert dsp.error is None
    assert report.exit_code == 0 and len(report.resumes) == 1, report.outcome
    assert len(runs) == 2
    # the fake pops whatever the stamp
    rejoin_first = int(dsp.popped[dsp.popped_at_fault[0]]["tick"])
    # Planned PLAN_S (100 ticks) before the RUN, and stamped from then: entered that far in.
    assert runs[1] - SLACK_TICKS <= rejoin_first <= runs[1] + 1, (rejoin_first, runs)
