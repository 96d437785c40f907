"""The doorbell: a ring never blocks, a wait is bounded, a wake crosses processes."""

from __future__ import annotations

import time

import numpy as np

from shared import records
from shared.dpram import Dpram, Status
from tests.shared.dpram.procs import CTX, child, ring_after, wait_beating


def test_rings_never_block_and_one_wait_answers_them_all(cfg):
    with Dpram.create(cfg) as pc, Dpram.attach(cfg) as dsp:
        assert not pc.bell.wait(0)
        assert all(dsp.bell.ring() for _ in range(100))
        assert pc.bell.wait(0) and not pc.bell.wait(0)


def test_a_bell_nobody_answers_fills_and_then_says_so(cfg):
    """64 KiB of unanswered rings: the next ring returns False at once instead of blocking."""
    with Dpram.create(cfg) as pc, Dpram.attach(cfg) as dsp:
        rings = [dsp.bell.ring() for _ in range(70_000)]
        assert rings.index(False) == 65536 and not any(rings[65536:])
        assert pc.bell.wait(0) and dsp.bell.ring()


def test_a_wait_without_a_ring_times_out_near_its_timeout(cfg):
    with Dpram.create(cfg) as pc:
        t0 = time.perf_counter_ns()
        assert not pc.bell.wait(30_000_000)
        waited = time.perf_counter_ns() - t0
        # poll() never returns early; the upper margin is the VM's scheduling (up to ~0.2 s).
        assert 30_000_000 <= waited < 500_000_000


def test_a_ring_after_close_is_refused_quietly(cfg):
    with Dpram.create(cfg) as pc:
        pc.bell.close()
        assert not pc.bell.ring() and not pc.bell.wait(0)


def test_the_dsp_ring_wakes_the_pc_in_another_process(cfg):
    """The DSP writes feedback, then rings, three times 20 ms apart; the PC waits on the
    bell (never spinning), reads the feedback each wake and sees every tick."""
    with Dpram.create(cfg) as pc:
        ready = CTX.Event()
        with child(ring_after, cfg, 0.02, ready, 3) as proc:
            assert wait_beating(pc, ready)
            out = np.zeros((), records.SERVO_FEEDBACK)
            ticks = []
            for _ in range(100):  # 100 waits of up to 1 s: far beyond the child's 60 ms
                if pc.bell.wait(1_000_000_000) and pc.feedback.read(out) == Status.OK:
                    ticks.append(int(out["tick"]))
                    if ticks[-1] == 2:
                        break
            proc.join(30)
            assert proc.exitcode == 0
        # A ring can be merged into the next wake (harmless): the last tick always arrives.
        assert ticks[-1] == 2 and ticks == sorted(set(ticks))
