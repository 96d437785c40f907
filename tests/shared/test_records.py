"""The per-tick records: units in every name, aligned layouts, a version that moves with them,
and record views that read and write the record in place."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from hal import Command, Feedback
from shared.records import (
    BOARD_COMMAND,
    BOARD_FEEDBACK,
    LAYOUT_VERSION,
    RECORDS,
    SETPOINT,
    RecordView,
    new_record,
)

# Field-name endings that state a unit, and the fields that have none of their own (a count of
# ticks or counts, bit masks and words, enumerations, flags).
UNIT_SUFFIXES = ("_m", "_mps", "_mps2", "_n", "_ns", "_v", "_a", "_kg", "_m_rad", "_ticks")
UNITLESS = {"counts", "raw_counts", "tick", "status", "state", "faults", "amp_enabled",
            "amp_fault_mask", "encoder_fault_mask", "enable", "valid", "fk_status",
            "fk_iterations", "overruns", "board_status", "fifo_level", "model_tick",
            "setpoint_tick", "truth_valid",
            "pose_rate"}   # m/s and rad/s mixed, like pose_m_rad; said in its comment

# The layout version and the layouts it stands for. A change of any record must bump
# LAYOUT_VERSION (two processes built from different sources then refuse each other) and
# enter its fingerprint here.
FINGERPRINTS = {1: "929ffc8ddb874fa7", 2: "31edec49601b2e5f"}   # 2: host_paused_ns


def _fingerprint() -> str:
    text = repr([(name, RECORDS[name].descr, RECORDS[name].itemsize) for name in sorted(RECORDS)])
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _leaves(dtype: np.dtype, prefix: str = "", offset: int = 0):
    """(dotted name, dtype, absolute offset) of every plain field, nested records unfolded."""
    for name in dtype.names:
        ftype, off = dtype.fields[name][:2]
        if ftype.names:
            yield from _leaves(ftype, f"{prefix}{name}.", offset + off)
        else:
            yield f"{prefix}{name}", ftype, offset + off


@pytest.mark.parametrize("name", sorted(RECORDS))
def test_every_field_names_its_unit(name):
    missing = [f for f, _, _ in _leaves(RECORDS[name])
               if f.rpartition(".")[2] not in UNITLESS
               and not f.rpartition(".")[2].endswith(UNIT_SUFFIXES)]
    assert not missing, f"{name}: fields without a unit in their name: {missing}"


@pytest.mark.parametrize("name", sorted(RECORDS))
def test_fields_sit_on_their_natural_boundary(name):
    dtype = RECORDS[name]
    assert dtype.isalignedstruct
    for field, ftype, offset in _leaves(dtype):
        base = ftype.base if ftype.shape else ftype
        assert offset % base.alignment == 0, f"{name}.{field} at offset {offset}"
    assert dtype.itemsize % 8 == 0, f"{name}: {dtype.itemsize} bytes, not a whole number of words"


def test_layout_version_moves_with_the_layouts():
    assert FINGERPRINTS.get(LAYOUT_VERSION) == _fingerprint(), (
        f"the record layouts changed (fingerprint {_fingerprint()}): bump LAYOUT_VERSION "
        "and record the new fingerprint in FINGERPRINTS")


class _Setpoint(RecordView):
    DTYPE = SETPOINT
    __slots__ = ()


def test_array_fields_are_views_and_assignment_writes_in_place():
    sp = _Setpoint()
    view = sp.l_d_m
    view[2] = 0.61
    assert sp.record["l_d_m"][2] == 0.61
    sp.l_d_m = np.full(6, 0.6)                  # assigning copies into the record ...
    assert sp.l_d_m is view                      # ... and keeps the view
    assert np.all(sp.record["l_d_m"] == 0.6)
    sp.tick = 41
    sp.tick += 1
    assert sp.record["tick"] == 42 and isinstance(sp.tick, int)


def test_a_view_on_a_trace_row_writes_the_trace():
    trace = np.zeros(3, SETPOINT)
    sp = _Setpoint(trace[1:2].reshape(()))
    sp.l_dd_d_mps2[:] = 1.5
    sp.tick = 7
    assert trace["tick"].tolist() == [0, 7, 0]
    assert np.all(trace["l_dd_d_mps2"][1] == 1.5) and not trace["l_dd_d_mps2"][0].any()
    copy = np.zeros(2, SETPOINT)
    copy[0] = sp.record
    assert copy["tick"][0] == 7


def test_a_record_of_another_layout_is_refused():
    with pytest.raises(TypeError, match=r"_Setpoint record: found .* expected one record"):
        _Setpoint(new_record(BOARD_COMMAND))
    with pytest.raises(TypeError, match=r"of shape \(2,\)"):
        _Setpoint(np.zeros(2, SETPOINT))


def test_board_feedback_and_command_are_views_with_their_old_attributes():
    fb, cmd = Feedback(), Command()
    assert fb.record.dtype == BOARD_FEEDBACK and cmd.record.dtype == BOARD_COMMAND
    for name in ("t_ns", "period_ns", "leg_length_m", "counts", "raw_counts", "adc_v",
                 "motor_current_a", "dac_v", "timer_ticks", "amp_enabled", "amp_fault_mask",
                 "encoder_fault_mask", "status"):
        getattr(fb, name)
    assert fb.counts.dtype == np.int64 and fb.adc_v.shape == (16,) and fb.dac_v.shape == (8,)
    assert cmd.force_n.shape == (6,) and cmd.aux_v.shape == (2,)
    assert cmd.enable is False
    cmd.enable = True
    assert cmd.enable is True and bool(cmd.record["enable"])
    with pytest.raises(AttributeError):
        fb.not_a_field = 1                       # slots: a typo cannot add a field silently


def test_record_words_index_every_8_byte_field_in_place():
    from shared.records import TELEMETRY, field_word, new_record, record_words

    tel = new_record(TELEMETRY)
    words = record_words(tel)
    assert words.size * 8 == TELEMETRY.itemsize
    words[field_word(TELEMETRY, "status", "model_tick")] = -7
    assert tel["status"]["model_tick"] == -7
    l_m = field_word(TELEMETRY, "feedback", "l_m")
    words[l_m:l_m + 6].view(np.float64)[:] = np.arange(6.0)
    assert tel["feedback"]["l_m"].tolist() == [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]


def test_field_word_refuses_a_field_off_the_word_grid():
    from shared.records import DYNAMICS, field_word

    with pytest.raises(ValueError, match=r"fk_iterations: found byte offset \d+"):
        field_word(DYNAMICS, "fk_iterations")           # the second of two int32: 4 mod 8
