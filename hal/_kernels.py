"""The board's device logic as compiled kernels: the one definition of the encoder unwrap,
the plausibility check, the ADC/DAC scaling and the force and volt quantisation.

``board_read`` is all of ``Board.read``'s work after the port's ``read_inputs`` and
``board_write`` all of ``Board.write``'s before ``write_outputs``, each one call with an
eager signature, writing straight into the records through their word views
(``shared.records.record_words``; a float64 view of the same bytes for the float fields).
Inside the paced 1 ms loop a Python-level operation costs 3-10x its hot figure: one call of
~0.6 us replaces some forty list and numpy operations. The small kernels (``unwrap_into``,
``force_codes``, ``volts_codes``, ``codes_volts``) are what hal._scaling's classes call and
what the two board kernels are made of.

Nothing here raises on data (and no loop runs past the shorter of its arrays: numba does
not check bounds): a non-finite force or voltage is sent as code 0 and flagged,
an implausible counter step is flagged in the mask. Imported when a Board (or a scaling
object) is built, never by ``import hal`` (tests/hal/test_no_numba.py): numba is 0.15 s and
65 MB that the DSP process pays before it needs them.

The bottom of hal's kernels: the flags it returns are ``hal.Status`` bits (SATURATED,
BAD_COMMAND), and it imports none of its users (hal._scaling's classes and hal._board call
it; the loopback board's simulated hardware is hal._loopback_kernels): shared.numba_cache
keys each kernel's cache on the sources it imports, so an edit of a user recompiles nothing
here (tests/hal/test_kernel_imports.py holds the direction).
"""

from __future__ import annotations

import numpy as np
from numba import njit, types

from hal._port import (
    ALL_LEGS,
    AMP_FAULT_SHIFT,
    CODE_MAX,
    CODE_MIN,
    COUNTER_BITS,
    VOLTS_PER_CODE,
    WATCHDOG_BITTEN,
)
from hal._types import Status
from shared import numba_cache
from shared.records import BOARD_FEEDBACK, N_ADC, N_DAC, N_LEGS, field_word

numba_cache.install()  # before the first @njit (see shared.numba_cache)

# Status bits as plain ints (compiled in as constants). The scaling kernels return them:
# OK, SATURATED (a force beyond the peak, clipped), NOT_FINITE (Status.BAD_COMMAND: a
# non-finite force or voltage, sent as 0).
_IO_ERROR, _WATCHDOG, _AMPLIFIER, _ENCODER = (int(Status.IO_ERROR), int(Status.WATCHDOG),
                                              int(Status.AMPLIFIER), int(Status.ENCODER))
OK, SATURATED, NOT_FINITE = 0, int(Status.SATURATED), int(Status.BAD_COMMAND)
_LOW_F, _HIGH_F = float(CODE_MIN), float(CODE_MAX)
# Feedback words (the record layout is compiled in: shared/records.py is a kernel source).
(_W_T, _W_PERIOD, _W_L, _W_COUNTS, _W_RAW, _W_ADC, _W_AMPS, _W_DAC, _W_TIMER, _W_AMP_ENABLED,
 _W_AMP_FAULT, _W_ENC_FAULT, _W_STATUS) = (field_word(BOARD_FEEDBACK, f) for f in (
    "t_ns", "period_ns", "leg_length_m", "counts", "raw_counts", "adc_v", "motor_current_a",
    "dac_v", "timer_ticks", "amp_enabled", "amp_fault_mask", "encoder_fault_mask", "status"))
# ForceDac parameters, float64 (5,): codes per newton, the fast limit (N), the peak force
# (N), the lowest and highest code.
P_CPN, P_FAST, P_PEAK, P_LOW, P_HIGH = range(5)
# Board read parameters, float64 (N_READ_PARAMS,): metres per count, counts per ns a leg may
# move, amperes per volt.
N_READ_PARAMS = 3
R_MPC, R_MAX_CPNS, R_APV = range(N_READ_PARAMS)
# board_read's state, int64 (N_READ_STATE,): whether a read is there to check the next one
# against, its t_ns, the unwrap's steps (N_LEGS, scratch), then from S_PARAMS the R_*
# parameters as float64 words (one array: each kernel argument costs ~35 ns a call).
S_CHECKED, S_T, S_DELTA = range(3)
S_PARAMS = S_DELTA + N_LEGS
N_READ_STATE = S_PARAMS + N_READ_PARAMS

_I = types.int64
_W, _F, _W2 = types.int64[::1], types.float64[::1], types.int64[:, ::1]


@njit(types.void(_W, _W2, _I, _W), cache=True, nogil=True)
def unwrap_into(raw, counts, bits, delta):                            # pragma: no cover
    """One reading ``raw`` (n,) of ``bits``-bit counters into ``counts`` (2, n) int64 (row 0
    the last raw reading, row 1 the wide count); ``delta`` (n,) gets the changes, counts: the
    sign-extended modular difference (raw - last + half) mod 2^bits - half (a mask: the
    modulus is a power of two), the true motion while a leg moves < 2^(bits-1) counts."""
    half = np.int64(1) << (bits - 1)
    mask = (np.int64(1) << bits) - 1
    for i in range(min(raw.size, counts.shape[1], delta.size)):
        d = ((raw[i] - counts[0, i] + half) & mask) - half
        delta[i] = d
        counts[1, i] += d
        counts[0, i] = raw[i]


@njit(_I(_F, _W, _F), cache=True, nogil=True)
def force_codes(force, out, p):                                       # pragma: no cover
    """Codes of ``force`` (n,), N, into ``out[:n]``: round(F * codes per newton) to even,
    within the peak force's codes and the converter's; returns OK or SATURATED (|F| beyond
    the peak: a force within it whose code falls past the converter's last code, 720 N ->
    2048, is clipped silently as a quantisation edge) | NOT_FINITE (sent as 0)."""
    cpn, fast = p[P_CPN], p[P_FAST]
    flags = OK
    for i in range(min(force.size, out.size)):
        f = force[i]
        if -fast <= f <= fast:                 # False for NaN
            out[i] = np.int64(np.rint(f * cpn))
        elif not np.isfinite(f):
            flags |= NOT_FINITE
            out[i] = 0
        else:
            if abs(f) > p[P_PEAK]:
                flags |= SATURATED
            out[i] = np.int64(min(max(np.rint(f * cpn), p[P_LOW]), p[P_HIGH]))
    return flags


@njit(_I(_F, _W), cache=True, nogil=True)
def volts_codes(volts, out):                                          # pragma: no cover
    """Codes of ``volts`` (n,) into ``out[:n]``: nearest (to even), within the converter's
    range; a non-finite voltage is sent as 0 V. Returns OK or NOT_FINITE."""
    flags = OK
    for i in range(min(volts.size, out.size)):
        v = volts[i]
        if np.isfinite(v):
            out[i] = np.int64(min(max(np.rint(v / VOLTS_PER_CODE), _LOW_F), _HIGH_F))
        else:
            flags |= NOT_FINITE
            out[i] = 0
    return flags


@njit(types.void(_W, _F), cache=True, nogil=True)
def codes_volts(codes, out):                                          # pragma: no cover
    """Volts of converter ``codes`` (n,) into ``out[:n]``: code * VOLTS_PER_CODE."""
    for i in range(min(codes.size, out.size)):
        out[i] = codes[i] * VOLTS_PER_CODE


@njit(types.void(_F, _F, types.float64), cache=True, nogil=True)
def volts_amps(volts, out, amps_per_volt):                            # pragma: no cover
    """Motor currents of the monitor ``volts`` (n,) into ``out[:n]``, A."""
    for i in range(min(volts.size, out.size)):
        out[i] = volts[i] * amps_per_volt


SIG_READ = _I(_W, _W, _W, _I, _I, _I, _I, _I, _I, _W, _W2, _F, _W)


@njit(SIG_READ, cache=True, nogil=True)
def board_read(counters, adc, dac_readback, timer, status, amp_enabled, faults, t_ns, period_ns,
               state, counts, zero, words):                           # pragma: no cover
    """Board.read's device logic on one reading (RawInputs' arrays and scalars) at ``t_ns``
    for ``period_ns``: the unwrap (``counts`` (2, 6), ``zero`` (6,): EncoderUnwrap's), leg
    lengths, the plausibility check against the time since the last read, ADC volts and
    motor amperes, DAC readback volts and the scalar fields, into the feedback record's
    ``words`` (int64; the float fields through a float64 view of them). ``state`` int64
    (N_READ_STATE,): the S_* words (the last read checked against, the unwrap's steps,
    the R_* parameters). ``faults``: the sticky bits so far; returns them with what this
    reading adds (also written to the status word): IO_ERROR alone, nothing else touched
    but the time words, for arrays of the wrong size (a driver's bug)."""
    words[_W_T] = t_ns
    words[_W_PERIOD] = period_ns
    if counters.size != N_LEGS or adc.size != N_ADC or dac_readback.size != N_DAC:
        faults |= _IO_ERROR
        words[_W_STATUS] = faults
        return faults
    fwords = words.view(np.float64)
    p = state.view(np.float64)[S_PARAMS:S_PARAMS + N_READ_PARAMS]
    delta = state[S_DELTA:S_DELTA + N_LEGS]
    unwrap_into(counters, counts, COUNTER_BITS, delta)
    mpc = p[R_MPC]
    for i in range(N_LEGS):
        fwords[_W_L + i] = (counts[1, i] - zero[i]) * mpc
        words[_W_COUNTS + i] = counts[1, i]
        words[_W_RAW + i] = counters[i]
    if state[S_CHECKED]:
        # The time the legs had to move: the caller's time since the last read, but never
        # less than one period (in lockstep t_ns may stand still or go back); plus 2 counts
        # of quantisation.
        limit = 2 + p[R_MAX_CPNS] * max(t_ns - state[S_T], period_ns)
        mask = 0
        for i in range(N_LEGS):
            if abs(delta[i]) > limit:
                mask |= 1 << i
        if mask:
            words[_W_ENC_FAULT] |= mask
            faults |= _ENCODER
    state[S_CHECKED], state[S_T] = 1, t_ns
    codes_volts(adc, fwords[_W_ADC:_W_ADC + N_ADC])
    volts_amps(fwords[_W_ADC:_W_ADC + N_LEGS], fwords[_W_AMPS:_W_AMPS + N_LEGS], p[R_APV])
    codes_volts(dac_readback, fwords[_W_DAC:_W_DAC + N_DAC])
    words[_W_TIMER] = timer
    words[_W_AMP_ENABLED] = amp_enabled
    amp = (status >> AMP_FAULT_SHIFT) & ALL_LEGS
    words[_W_AMP_FAULT] = amp
    if amp:
        faults |= _AMPLIFIER
    if status & WATCHDOG_BITTEN:
        faults |= _WATCHDOG
    words[_W_STATUS] = faults
    return faults


@njit(_I(_F, _W, _F), cache=True, nogil=True)
def board_write(command, codes, p):                                   # pragma: no cover
    """Board.write's device logic: ``command`` (8,) float64 (the forces (6,), N, then the
    spare volts (2,): the BOARD_COMMAND record's first words) to ``codes`` (8,) int64;
    returns the Status bits SATURATED and/or BAD_COMMAND (non-finite, sent as 0)."""
    return (force_codes(command[:N_LEGS], codes[:N_LEGS], p)
            | volts_codes(command[N_LEGS:N_DAC], codes[N_LEGS:N_DAC]))


def warm() -> None:
    """Run each kernel once (loaded or compiled at import: eager signatures; the first call
    of each then costs nothing inside a tick)."""
    counts, zero = np.zeros((2, N_LEGS), np.int64), np.zeros(N_LEGS)
    words = np.zeros(BOARD_FEEDBACK.itemsize // 8, np.int64)
    raw = np.zeros(N_LEGS, np.int64)
    state = np.zeros(N_READ_STATE, np.int64)
    state[S_CHECKED] = 1
    state.view(np.float64)[S_PARAMS:] = 1.0
    board_read(raw, np.zeros(N_ADC, np.int64), np.zeros(N_DAC, np.int64), 0, 0, 0, 0, 0, 1,
               state, counts, zero, words)
    board_write(np.zeros(N_DAC), np.zeros(N_DAC, np.int64), np.ones(5))
