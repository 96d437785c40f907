"""The loopback board's compiled hardware model (hal.loopback_hardware over
hal._loopback_kernels) against the plain-Python model it replaced, exactly; the watchdog's
one-check path and the timer's rule; the hot path allocates nothing."""

from __future__ import annotations

import math
import tracemalloc

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from hal import (
    COUNTER_BITS,
    N_COUNTERS,
    N_DAC,
    N_LEGS,
    TIMER_BITS,
    VOLTS_PER_CODE,
    WATCHDOG_BITTEN,
    RawInputs,
    SoftwareWatchdog,
)
from hal._watchdog import NEVER_NS, timer_ticks
from hal.loopback import COUNTS_PER_S_PER_V, LoopbackPort
from shared.config import load_config

CONFIG = load_config(None, ["hal.board=loopback"])
TIMEOUT_NS = LoopbackPort(CONFIG).timeout_ns


class ReferenceLoopback:
    """The loopback port as it was in plain Python (lists, math.floor, the watchdog's rule
    as three fields), kept as the oracle of the compiled model."""

    def __init__(self, t_ns: int):
        rng = np.random.default_rng(0)
        self.counts = [float(c) for c in rng.integers(0, 1 << 24, N_COUNTERS)]
        self.dac, self.enable, self.t_ns = [0] * N_DAC, 0, t_ns
        self.deadline, self.armed, self.bitten = 0, False, False

    def _run(self, t_ns):
        dt = max(t_ns - self.t_ns, 0) * 1e-9
        self.t_ns = max(t_ns, self.t_ns)
        if self.enable and dt:
            gain = VOLTS_PER_CODE * COUNTS_PER_S_PER_V * dt
            for i in range(N_LEGS):
                if self.enable >> i & 1:
                    self.counts[i] += self.dac[i] * gain

    def _run_until(self, t_ns):
        if self.armed and not self.bitten and t_ns >= self.deadline:
            self._run(self.deadline)
            self.bitten = True
            self.dac, self.enable = [0] * N_DAC, 0
        self._run(t_ns)

    def read(self, t_ns):
        self._run_until(t_ns)
        mask = (1 << COUNTER_BITS) - 1
        return ([math.floor(c) & mask for c in self.counts], self.dac + [0] * 8, self.dac,
                (t_ns * 1_000_000 // 1_000_000_000) & ((1 << TIMER_BITS) - 1),
                WATCHDOG_BITTEN if self.bitten else 0, self.enable)

    def write(self, t_ns, codes, enable):
        self._run_until(t_ns)
        if not self.bitten:
            self.armed, self.deadline = True, t_ns + TIMEOUT_NS
            self.dac, self.enable = list(codes), enable

    def preset(self, t_ns, counts):
        self._run_until(t_ns)
        self.counts = [float(c) for c in counts]

    def reset(self):
        self.bitten = self.armed = False
        self.dac, self.enable = [0] * N_DAC, 0


_GAP = st.one_of(st.sampled_from([0, -1, -700_000, TIMEOUT_NS - 1, TIMEOUT_NS,
                                  TIMEOUT_NS + 1]),
                 st.integers(0, 2 * TIMEOUT_NS), st.integers(0, 3_000_000))
_OP = st.one_of(
    st.tuples(st.just("read"), _GAP),
    st.tuples(st.just("write"), _GAP,
              st.lists(st.integers(-2048, 2047), min_size=N_DAC, max_size=N_DAC),
              st.integers(0, 63)),
    st.tuples(st.just("preset"), _GAP,
              st.lists(st.integers(0, (1 << 24) - 1), min_size=6, max_size=6)),
    st.tuples(st.just("reset"), _GAP),
)


@settings(max_examples=150, deadline=None)
@given(t0=st.integers(0, 10**13), ops=st.lists(_OP, min_size=1, max_size=60))
def test_the_compiled_model_is_the_python_model_exactly(t0, ops):
    """Counts, wrap, readback, ADC wiring, timer, status and enables after any sequence of
    writes, reads, presets and resets with gaps across the watchdog's deadline (and back in
    time), read after every step: equal, not close."""
    port, ref, raw = LoopbackPort(CONFIG), ReferenceLoopback(t0), RawInputs()
    port.open(t0)
    t = t0
    for op in ops:
        t += op[1]
        if op[0] == "write":
            assert port.write_outputs(t, 1_000_000, np.array(op[2], np.int64), op[3])
            ref.write(t, op[2], op[3])
        elif op[0] == "preset":
            port.preset_counters(t, np.array(op[2], np.int64))
            ref.preset(t, op[2])
        elif op[0] == "reset":
            port.reset(t)
            ref.reset()
        assert port.read_inputs(t, raw)
        counters, adc, readback, ticks, status, enable = ref.read(t)
        assert raw.counters.tolist() == counters
        assert raw.adc_codes.tolist() == adc and raw.dac_readback_codes.tolist() == readback
        assert (raw.timer_ticks, raw.status, raw.amp_enabled) == (ticks, status, enable)
        assert type(raw.timer_ticks) is int and type(raw.status) is int
    assert port._hw.counts.tolist() == ref.counts          # the float counts too
    port.close()


@given(t_ns=st.integers(-(1 << 62), (1 << 62)), hz=st.integers(1, 9 * 10**9),
       bits=st.integers(1, 40))
def test_timer_ticks_is_the_exact_product_rule(t_ns, hz, bits):
    mask = (1 << bits) - 1
    assert timer_ticks(t_ns, hz, mask) == (t_ns * hz // 1_000_000_000) & mask


@given(t_ns=st.integers(-(1 << 63), (1 << 63) - 1), hz=st.integers(1, 9 * 10**9),
       bits=st.sampled_from([TIMER_BITS, 1, 40, 62]))
def test_the_compiled_timer_is_the_same_function(t_ns, hz, bits):
    """int64 wraps in ``seconds * hz`` (t_ns up to 2^63): the low bits, all that is kept,
    stay exact."""
    from hal import _loopback_kernels

    mask = (1 << bits) - 1
    assert _loopback_kernels._ticks(t_ns, hz, mask) == timer_ticks(t_ns, hz, mask)


@given(st.lists(st.tuples(st.sampled_from(["refresh", "bite", "reset", "check"]),
                          st.integers(-5_000, 20_000)), max_size=40))
def test_expires_ns_is_the_watchdog_rule(steps):
    """``t >= expires_ns`` (a port's one check) is True exactly when the watchdog is armed,
    not bitten, and t has reached the deadline; NEVER_NS otherwise."""
    dog, t = SoftwareWatchdog(5_000), 0
    for action, dt in steps:
        t += dt
        if action == "refresh":
            dog.refresh(t)
        elif action == "bite":
            dog.bite()
        elif action == "reset":
            dog.reset()
        rule = dog.armed and not dog.bitten and t >= dog.deadline_ns
        assert (t >= dog.expires_ns) == rule == dog.expired(t)
        assert dog.expires_ns == (dog.deadline_ns if dog.armed and not dog.bitten
                                  else NEVER_NS)


def test_the_hot_path_allocates_nothing():
    """2000 cycles of read_inputs + write_outputs with the amplifiers on keep no memory (what
    is live at the end, ~100 B: the ints in ``raw`` and the loop's, not 2000 of anything) and
    never hold more than a few ints and one 3-tuple at once (~370 B peak; bound 512 B)."""
    port, raw = LoopbackPort(CONFIG), RawInputs()
    port.open(0)
    codes = np.array([100, -50, 30, 0, 20, -10, 5, 7], np.int64)
    for k in range(1, 50):                       # warm: caches, interned ints
        port.write_outputs(k * 1_000_000, 1_000_000, codes, 0b111111)
        port.read_inputs(k * 1_000_000, raw)
    tracemalloc.start()
    try:
        before, _ = tracemalloc.get_traced_memory()
        tracemalloc.reset_peak()
        for k in range(50, 2050):
            port.write_outputs(k * 1_000_000, 1_000_000, codes, 0b111111)
            port.read_inputs(k * 1_000_000, raw)
        after, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert after - before <= 128 and peak - before <= 512, (after - before, peak - before)
    assert raw.amp_enabled == 0b111111 and raw.status == 0
    port.close()
