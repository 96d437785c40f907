"""Device logic above the raw port: encoder unwrap, DAC quantisation and saturation, ADC."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hal import VOLTS_PER_CODE, CurrentAdc, EncoderUnwrap, ForceDac, Status, VoltsDac

MOD = 1 << 24
MPC = 0.025 / 12000


@settings(max_examples=200, deadline=None)
@given(start=st.integers(0, MOD - 1),
       steps=st.lists(st.integers(-(1 << 23) + 1, (1 << 23) - 1), min_size=1, max_size=60))
def test_unwrap_recovers_the_true_motion_across_the_24_bit_boundary(start, steps):
    u = EncoderUnwrap(1, MPC)
    u.start(np.array([start]))
    true = start
    for s in steps:
        true += s
        u.update(np.array([true % MOD]))
        assert u.wide[0] == true
        assert u.wide[0] % MOD == true % MOD     # the invariant of the wide count


@given(near=st.integers(-50, 50), step=st.integers(-3000, 3000))
def test_unwrap_near_the_wrap_and_the_zero_offset(near, step):
    u = EncoderUnwrap(1, MPC)
    raw0 = (MOD + near) % MOD          # just below or above the wrap
    u.start(np.array([raw0]))
    u.set_position(np.array([0.6]))
    u.update(np.array([(raw0 + step) % MOD]))
    out = np.zeros(1)
    assert u.position_into(out)[0] == pytest.approx(0.6 + step * MPC, abs=1e-12)


def test_unwrap_is_per_channel():
    u = EncoderUnwrap(3, MPC)
    u.start(np.array([MOD - 1, 0, 5]))
    d = u.update(np.array([1, MOD - 2, 5]))
    assert d.tolist() == [2, -2, 0]


@pytest.fixture
def dac():
    return ForceDac(72.0, 720.0)


@given(f=st.floats(-719.0, 719.0))
def test_dac_quantises_within_half_a_code(f):
    dac = ForceDac(72.0, 720.0)
    codes = np.zeros(1, dtype=np.int64)
    assert dac.codes_into(np.array([f]), codes) == ForceDac.OK
    assert abs(dac.force_of_codes(codes)[0] - f) <= 0.5 * 72.0 * VOLTS_PER_CODE + 1e-9


def test_dac_codes_of_known_forces(dac):
    codes = np.zeros(6, dtype=np.int64)
    dac.codes_into(np.array([0.0, 72.0, -72.0, 0.17, 0.18, 360.0]), codes)
    # 72 N = 1 V = 204.8 codes; one code = 0.3516 N.
    assert codes.tolist() == [0, 205, -205, 0, 1, 1024]


def test_dac_saturates_at_the_peak_force(dac):
    codes = np.zeros(4, dtype=np.int64)
    status = dac.codes_into(np.array([720.0, -720.0, 5000.0, -5000.0]), codes)
    assert status == ForceDac.SATURATED
    assert codes.tolist() == [2047, -2048, 2047, -2048]
    assert np.all(np.abs(dac.force_of_codes(codes)) <= 720.0)
    small = ForceDac(72.0, 360.0)              # a weaker drive saturates before the DAC does
    small.codes_into(np.array([500.0, -500.0, 0, 0]), codes)
    assert codes[:2].tolist() == [1024, -1024]


def test_dac_zeroes_non_finite_forces(dac):
    codes = np.full(3, 7, dtype=np.int64)
    assert dac.codes_into(np.array([np.nan, np.inf, 10.0]), codes) == ForceDac.NOT_FINITE
    assert codes.tolist() == [0, 0, 28]


def test_adc_codes_to_amperes():
    adc = CurrentAdc(0.8)
    volts, amps = np.zeros(3), np.zeros(3)
    adc.volts_into(np.array([2047, -2048, 1024]), volts)
    assert volts == pytest.approx([10.0 - VOLTS_PER_CODE, -10.0, 5.0])
    assert adc.amps_into(volts, amps) == pytest.approx(volts * 0.8)


def test_dac_reports_saturation_and_non_finite_independently(dac):
    codes = np.zeros(3, dtype=np.int64)
    status = dac.codes_into(np.array([np.nan, 5000.0, 10.0]), codes)
    assert status == ForceDac.SATURATED | ForceDac.NOT_FINITE     # neither hides the other
    assert codes.tolist() == [0, 2047, 28]


def test_the_scaling_flags_are_the_kernels_status_bits(dac):
    # hal._kernels returns Status bits itself (Board.write ORs them into its word); the
    # classes above it name the same bits, declared once in hal.Status.
    from hal import _kernels

    assert (ForceDac.SATURATED, ForceDac.NOT_FINITE) == (Status.SATURATED, Status.BAD_COMMAND)
    assert (_kernels.SATURATED, _kernels.NOT_FINITE) == (Status.SATURATED, Status.BAD_COMMAND)
    assert VoltsDac.NOT_FINITE == Status.BAD_COMMAND and ForceDac.OK == VoltsDac.OK == 0
    codes = np.zeros(8, dtype=np.int64)
    assert _kernels.force_codes(np.array([np.nan, 5000.0]), codes, dac.params) == int(
        Status.SATURATED | Status.BAD_COMMAND)
    assert _kernels.volts_codes(np.array([np.inf]), codes) == int(Status.BAD_COMMAND)
    command = np.zeros(8)
    command[7] = np.nan                          # a spare channel alone: BAD_COMMAND
    assert _kernels.board_write(command, codes, dac.params) == int(Status.BAD_COMMAND)
    command[7], command[0] = 0.0, -800.0         # a force beyond the peak alone: SATURATED
    assert _kernels.board_write(command, codes, dac.params) == int(Status.SATURATED)
    command[0] = 100.0
    assert _kernels.board_write(command, codes, dac.params) == 0


def test_spare_dac_volts_non_finite_are_zero_and_reported():
    aux = VoltsDac()
    codes = np.full(2, 7, dtype=np.int64)
    assert aux.codes_into(np.array([np.inf, -np.inf]), codes) == VoltsDac.NOT_FINITE
    assert codes.tolist() == [0, 0]                  # not full scale
    assert aux.codes_into(np.array([np.nan, 1.0]), codes) == VoltsDac.NOT_FINITE
    assert codes.tolist() == [0, 205]
    assert aux.codes_into(np.array([12.0, -1e300]), codes) == VoltsDac.OK   # the rails
    assert codes.tolist() == [2047, -2048]


def test_saturation_compares_the_requested_force_with_the_peak(dac):
    """Not the code with the converter's last code: 720 N (= peak) rounds to code 2048 and is
    clipped to 2047 as a quantisation edge, not a saturation; 720.01 N is one."""
    codes = np.zeros(1, dtype=np.int64)
    for force, code in ((720.0, 2047), (719.9, 2047), (-720.0, -2048), (-719.9, -2048)):
        assert dac.codes_into(np.array([force]), codes) == ForceDac.OK, force
        assert codes[0] == code
    for force in (720.01, -720.01):
        assert dac.codes_into(np.array([force]), codes) == ForceDac.SATURATED
    weak = ForceDac(72.0, 700.0)       # its peak code (1991) lies within the converter's range
    assert weak.codes_into(np.array([700.0]), codes) == ForceDac.OK and codes[0] == 1991
    assert weak.codes_into(np.array([700.1]), codes) == ForceDac.SATURATED and codes[0] == 1991


@given(f=st.floats(-3000.0, 3000.0))
def test_saturated_exactly_when_beyond_the_peak(f):
    dac = ForceDac(72.0, 720.0)
    codes = np.zeros(1, dtype=np.int64)
    status = dac.codes_into(np.array([f]), codes)
    assert (status == ForceDac.SATURATED) == (abs(f) > 720.0)
    assert -2048 <= codes[0] <= 2047 and abs(dac.force_of_codes(codes)[0]) <= 720.0
