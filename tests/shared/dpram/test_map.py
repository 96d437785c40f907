"""The segment's map: built from the records, aligned, non-overlapping, versioned."""

from __future__ import annotations

import dataclasses

import pytest

from shared import records
from shared.dpram import Dpram, segment_map
from shared.dpram._map import CONTROL_BYTES, HEADER, LINE, SIDE, resolve_checksum
from shared.errors import StartupError


@pytest.mark.parametrize(("fifo", "tele"), [(2, 2), (8, 64), (256, 4096), (65536, 2)])
def test_blocks_are_on_their_own_lines_and_do_not_overlap(fifo, tele):
    m = segment_map(fifo, tele)
    blocks = sorted([
        (0, HEADER.itemsize), (m.sides[0], SIDE.itemsize), (m.sides[1], SIDE.itemsize),
        (m.dynamics, CONTROL_BYTES + records.DYNAMICS.itemsize),
        (m.feedback, CONTROL_BYTES + records.SERVO_FEEDBACK.itemsize),
        (m.fifo_head, 8), (m.fifo_tail, 8), (m.fifo_slots, fifo * m.fifo_slot_bytes),
        (m.telemetry_count, 8), (m.telemetry_slots, tele * m.telemetry_slot_bytes),
    ])
    for (a, size), (b, _) in zip(blocks, blocks[1:]):
        assert a % LINE == 0 and a + size <= b
    assert blocks[-1][0] + blocks[-1][1] <= m.segment_bytes and m.segment_bytes % LINE == 0
    # Every slot's payload on an 8-byte boundary: records are align=True.
    assert m.fifo_slot_bytes % 8 == 0 and m.telemetry_slot_bytes % 8 == 0
    assert m.fifo_slot_bytes >= 8 + records.SETPOINT.itemsize
    assert m.telemetry_slot_bytes >= CONTROL_BYTES + records.TELEMETRY.itemsize


def test_a_peer_built_with_another_records_layout_is_refused(cfg, monkeypatch):
    """The map's version includes records.LAYOUT_VERSION: a creator built from other record
    sources (simulated by bumping it while creating) is refused by this build's attach."""
    monkeypatch.setattr(records, "LAYOUT_VERSION", records.LAYOUT_VERSION + 1)
    dp = Dpram.create(cfg)
    monkeypatch.undo()
    try:
        with pytest.raises(StartupError, match="another layout version: records_version"):
            Dpram.attach(cfg)
    finally:
        dp.close()


@pytest.mark.parametrize("checksum", ["on", "off"])
def test_the_attacher_follows_the_creators_capacities_and_checksum(cfg, checksum):
    with Dpram.create(dataclasses.replace(cfg, checksum=checksum)):
        other = dataclasses.replace(cfg, fifo_capacity=1024, telemetry_capacity=2,
                                    checksum="off" if checksum == "on" else "on")
        with Dpram.attach(other) as dsp:
            assert (dsp.setpoints.capacity, dsp.telemetry.capacity) == (8, 64)
            assert dsp.segment.checksum == (checksum == "on")
            assert dsp.feedback._crc == dsp.setpoints._crc == dsp.telemetry._crc


@pytest.mark.parametrize(("choice", "machine", "on"), [
    ("auto", "x86_64", False), ("auto", "AMD64", False), ("auto", "aarch64", True),
    ("auto", "arm64", True), ("auto", "riscv64", True), ("on", "x86_64", True),
    ("off", "aarch64", False),
])
def test_the_crc_guard_is_on_by_default_where_the_memory_order_is_weaker(choice, machine, on):
    assert resolve_checksum(choice, machine) is on
