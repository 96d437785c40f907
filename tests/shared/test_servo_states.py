"""The supervisor's states and fault word: distinct values, board faults, names."""

from __future__ import annotations

import numpy as np

from shared.servo_states import Fault, ServoState, fault_names, state_name


def test_fault_bits_are_distinct_single_bits():
    bits = [int(f) for f in Fault]
    assert len(set(bits)) == len(bits) and all(b & (b - 1) == 0 for b in bits)


def test_board_faults_and_names():
    assert Fault.board() == int(Fault.BOARD_IO | Fault.BOARD_WATCHDOG | Fault.AMPLIFIER
                                | Fault.ENCODER)
    assert fault_names(int(Fault.FIFO_UNDERFLOW | Fault.BOARD_IO)) == ["BOARD_IO",
                                                                       "FIFO_UNDERFLOW"]
    assert fault_names(0) == []


def test_states_fit_the_records_state_field():
    assert [s.value for s in ServoState] == list(range(len(ServoState)))
    assert max(ServoState) < 2**31


def test_state_names_and_a_state_of_nobody():
    assert state_name(ServoState.RUNNING) == "RUNNING"
    assert state_name(np.int32(ServoState.HOLD)) == "HOLD"      # as read from a record
    assert state_name(99) == "state 99"


def test_the_model_age_counts_only_while_running_on_a_pc_model():
    from shared.records import TELEMETRY
    from shared.servo_states import pc_model_rows

    tel = np.zeros(4, TELEMETRY)
    tel["feedback"]["state"] = [ServoState.RUNNING, ServoState.RUNNING, ServoState.HOLD,
                                ServoState.RUNNING]
    tel["status"]["model_tick"] = [5, -1, 5, 0]          # -1: the start model
    assert pc_model_rows(tel).tolist() == [True, False, False, True]
