"""The PC's own bound on a DSP that stops ticking while its heartbeat looks fresh (issue 17:
a planted bug that ignored the heartbeat's age made the run wait for ever): no new tick for
``[dpram] heartbeat_timeout_s`` ends the run, exit 1, naming it."""

from __future__ import annotations

import os

from pc_host.host import PcHost
from pc_host.trajectory import load_trajectory
from shared.config import load_config
from shared.dpram import Dpram
from tests.pc_host.host.fake_dsp import FakeDsp


def test_a_dsp_that_stops_ticking_with_a_fresh_looking_heartbeat_ends_the_run(monkeypatch):
    config = load_config(None, [f"dpram.instance='pct-stuck-{os.getpid()}'",
                                "host.settle_s=0.05", "dpram.heartbeat_timeout_s=0.2"])
    # The heartbeat's age ignored: only the ticks can tell the DSP has stopped.
    monkeypatch.setattr(Dpram, "peer_alive", lambda self, now_ns: True)
    with FakeDsp(config, freeze_at_run_tick=50) as dsp:
        report = PcHost(config, load_trajectory("ptp:x=5mm,T=2")).run()
    assert dsp.error is None
    assert report.exit_code == 1, report.outcome
    assert "the DSP stopped ticking" in report.outcome
    assert "heartbeat_timeout_s" in report.outcome
    assert report.pushed < 500
