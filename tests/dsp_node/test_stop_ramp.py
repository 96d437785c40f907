"""The controlled stop's ramp (dsp_node._kernels.ramp_start / ramp_step): against the
closed-form jerk-limited stop, and its properties on random starts (the rate monotone to 0,
|a| <= the deceleration, |jerk| <= the limit, the legs stopping together)."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from dsp_node._kernels import RAMP_MIN_SHARE, ramp_start, ramp_step
from shared.dpram import Command
from shared.servo_states import ServoState
from tests.dsp_node.lockstep import run

DT = 1e-3


def ramp(v0, a0, decel, jerk, max_steps=20_000):
    """The ramp run to rest: positions, rates, accelerations (n + 1, 6) from the start."""
    p, v, a = np.zeros(6), np.array(v0, float), np.array(a0, float)
    d_lim, j_lim = np.zeros(6), np.zeros(6)
    ramp_start(v, a, decel, jerk, d_lim, j_lim)
    rows = [(p.copy(), v.copy(), a.copy())]
    for _ in range(max_steps):
        moving = ramp_step(p, v, a, d_lim, j_lim, DT)
        rows.append((p.copy(), v.copy(), a.copy()))
        if not moving:
            break
    else:
        raise AssertionError(f"no rest after {max_steps} steps")
    return tuple(np.array(c) for c in zip(*rows, strict=True))


def reference_rate(v0: float, decel: float, jerk: float, t: float) -> float:
    """The closed-form stop from v0 >= 0 at rest acceleration: the deceleration rises at
    ``jerk`` to at most ``decel``, holds, falls back to 0 as the rate reaches 0."""
    t1 = min(decel / jerk, math.sqrt(v0 / jerk))
    peak = jerk * t1
    t2 = max(0.0, v0 / peak - t1) if peak > 0 else 0.0
    total = 2 * t1 + t2
    if t <= t1:
        return v0 - jerk * t * t / 2
    if t <= t1 + t2:
        return v0 - jerk * t1 * t1 / 2 - peak * (t - t1)
    tau = max(0.0, total - t)
    return jerk * tau * tau / 2


def reference_distance(v0: float, decel: float, jerk: float) -> float:
    """The closed form's stop distance: v0 T / 2 (its rate is symmetric about T / 2), T =
    v0 / decel + decel / jerk when the deceleration reaches its limit, 2 sqrt(v0 / jerk)
    when it does not."""
    if v0 >= decel * decel / jerk:
        return v0 * (v0 / decel + decel / jerk) / 2
    return v0 * math.sqrt(v0 / jerk)


def test_the_ramp_follows_the_closed_form_stop():
    for v0, decel, jerk in ((0.1, 20.0, 1000.0), (0.5, 20.0, 1000.0), (1.2, 5.0, 200.0),
                            (0.01, 20.0, 1000.0)):
        p, v, _ = ramp([v0, -v0 / 2, 0, 0, 0, 0], np.zeros(6), decel, jerk)
        t = np.arange(len(v)) * DT
        want = np.array([reference_rate(v0, decel, jerk, x) for x in t])
        assert np.abs(v[:, 0] - want).max() <= 3 * jerk * DT * DT, (v0, decel, jerk)
        d = reference_distance(v0, decel, jerk)
        assert abs(p[-1, 0] - d) <= 2 * v0 * DT, (p[-1, 0], d)
        assert abs(p[-1, 1] + d / 2) <= 2 * v0 * DT      # the slower leg: half the way


starts = st.lists(st.floats(-1.25, 1.25), min_size=6, max_size=6)
accs = st.lists(st.floats(-20.0, 20.0), min_size=6, max_size=6)


@settings(max_examples=200, deadline=None)
@given(v0=starts, a0=accs, decel=st.floats(1.0, 40.0), jerk=st.floats(50.0, 5000.0))
def test_the_ramp_stops_within_its_limits(v0, a0, decel, jerk):
    a0 = np.clip(a0, -decel, decel)
    _, v, a = ramp(v0, a0, decel, jerk)
    assert not v[-1].any() and not a[-1].any()
    d_lim, j_lim = np.zeros(6), np.zeros(6)
    ramp_start(np.array(v0, float), a0, decel, jerk, d_lim, j_lim)
    for j in range(6):
        # The jerk within its leg's limit (the last step to rest included), the deceleration
        # within the limit, and the rate never reversing once the acceleration has settled.
        assert np.abs(np.diff(a[:, j])).max() <= j_lim[j] * DT * (1 + 1e-9) + 1e-12
        assert np.abs(a[:, j]).max() <= max(decel, abs(a0[j])) * (1 + 1e-9)
        sign = np.sign(d_lim[j])
        u = sign * v[:, j]
        settled = np.flatnonzero(sign * a[:, j] <= 0)
        if len(settled):
            tail = u[settled[0]:]
            assert (np.diff(tail) <= 1e-12).all(), "the rate must fall monotonically"
            assert tail.min() >= -1e-12, "the rate must not reverse"
    assert (j_lim >= RAMP_MIN_SHARE * jerk * (1 - 1e-12)).all()


@settings(max_examples=100, deadline=None)
@given(v0=starts, decel=st.floats(1.0, 40.0), jerk=st.floats(50.0, 5000.0))
def test_legs_stop_together_along_their_path(v0, decel, jerk):
    """From rest acceleration every leg's rate is the fastest's scaled (the platform stops
    along its path): the legs of at least a tenth of the fastest speed end on the same tick."""
    v0 = np.array(v0)
    fastest = np.abs(v0).max()
    _, v, _ = ramp(v0, np.zeros(6), decel, jerk)
    last = [np.flatnonzero(v[:, j])[-1] if v[:, j].any() else 0 for j in range(6)]
    together = np.abs(v0) >= RAMP_MIN_SHARE * fastest
    if fastest > 0:
        ends = np.array(last)[together]
        assert ends.max() - ends.min() <= 1


def _stop_at_speed(config, command):
    """A 20 mm / 30 mrad min-jerk move in 220 ms (the fastest leg 0.18 m/s, as the paper's
    fastest point) with ``command`` at its fastest tick, in lock-step on the simulated board.
    Returns the trace, the tick of the command and the largest force change a tick of the
    tracking before it."""
    at = 20 + 110
    trace = run(config, n_ticks=700, move_ticks=220, events={at: command})
    u = trace["feedback"]["u_n"]
    tracking = np.abs(np.diff(u[25:at], axis=0)).max()
    return trace, at, tracking


def _overshoot_m(trace, at):
    """How far the true legs went past where the ramp stopped them (m, the largest leg)."""
    sp = trace["setpoint"]
    stop = sp["l_d_m"][-1]
    direction = np.sign(sp["l_dot_d_mps"][at - 1])
    return float((direction * (trace["true_l_m"][at:] - stop)).max())


def test_hold_at_full_speed_ramps_down(config):
    """HOLD at the fastest point: the target decelerates (no velocity step: before, 355-546 N
    in one tick), every force change a tick within 100 N (3x the paper's tracking's own;
    measured 32 N), the legs no further than 0.2 mm past the stop point."""
    trace, at, tracking = _stop_at_speed(config, Command.HOLD)
    fb = trace["feedback"]
    assert np.abs(trace["setpoint"]["l_dot_d_mps"][at - 1]).max() > 0.15
    assert fb["state"][-1] == ServoState.HOLD
    assert np.abs(np.diff(fb["u_n"][at - 1:], axis=0)).max() <= 100.0
    assert _overshoot_m(trace, at) <= 0.2e-3
    ramp = trace["setpoint"]["l_dot_d_mps"][at:at + 100]
    assert (np.abs(ramp).max(1)[:-1] > 0).any() and not ramp[-1].any()   # it ramped, then held


def test_stop_at_full_speed_ramps_down_then_drives_off(config):
    """STOP at the fastest point: the same ramp, at rest, then IDLE (amplifiers off, brakes on;
    the drives' last force to 0 is the brakes' to hold, not a step of the servo's)."""
    trace, at, _ = _stop_at_speed(config, Command.STOP)
    fb = trace["feedback"]
    states = fb["state"][at:]
    assert states[-1] == ServoState.IDLE
    on = at + np.flatnonzero(states == ServoState.STOPPING)
    assert np.abs(np.diff(fb["u_n"][at - 1:on[-1] + 1], axis=0)).max() <= 100.0
    assert _overshoot_m(trace, at) <= 0.2e-3
