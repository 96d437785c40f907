"""Two processes on one mailbox: a writer at full speed, a reader checking every read."""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import pytest

from shared import records
from shared.dpram import Dpram, Status
from tests.shared.dpram.procs import CTX, child, wait_beating, write_feedback

N_WRITES = 1_000_000


@pytest.mark.parametrize("checksum", ["off", "on"])
def test_no_torn_read_is_ever_accepted_from_a_full_speed_writer(cfg, checksum):
    """Every word of every record written is the write's number k (1..N): a whole copy has
    all words equal, and k never goes back. The reader reads as fast as it can while the
    DSP-side child writes N_WRITES records; every OK read is checked. Without the crc32 the
    sequence counters alone hold (x86-64 here); with it, both guards do."""
    cfg = dataclasses.replace(cfg, checksum=checksum)
    with Dpram.create(cfg) as pc:
        ready, go = CTX.Event(), CTX.Event()
        with child(write_feedback, cfg, N_WRITES, ready, go) as proc:
            assert wait_beating(pc, ready), "the writer did not attach"
            out = np.zeros((), records.SERVO_FEEDBACK)
            words = out.reshape(1).view(np.uint64)
            read = pc.feedback.read
            accepted = bad = last = 0
            deadline = time.monotonic() + 120
            go.set()
            for i in range(1 << 40):  # bounded by the deadline below
                if read(out) == Status.OK:
                    accepted += 1
                    k = int(words[0])
                    if words.min() != words.max() or k < last:
                        bad += 1
                    last = k
                    if last == N_WRITES:
                        break
                if i & 0xFFF == 0 and (time.monotonic() > deadline or not proc.is_alive()):
                    read(out)  # the last write, if the writer finished between two reads
                    last = max(last, int(words[0]))
                    break
            proc.join(30)
            assert proc.exitcode == 0
        fb = pc.feedback
        print(f"\ncrc32 {checksum}: {N_WRITES} writes; {accepted} reads accepted, {fb.retries} torn attempts "
              f"detected and retried, {fb.torn} reads gave up (TORN)")
        assert bad == 0, f"{bad} of {accepted} accepted reads were torn or went back"
        assert last == N_WRITES, f"the last record read was write {last} of {N_WRITES}"
        assert fb.retries > 0, "no torn attempt was detected: the reader never met the writer"
