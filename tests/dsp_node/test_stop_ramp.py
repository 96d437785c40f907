"""The controlled stop's ramp (dsp_node._kernels.ramp_start / ramp_step): against the
closed-form jerk-limited stop, and its properties on random starts (the rate monotone to 0,
|a| <= the deceleration, |jerk| <= the limit, every leg in the same phase on every tick and
all stopping on the same one); the stop of the servo at speed in lock-step."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from dsp_node._kernels import R_DONE, R_HELD, R_N, R_N_PLAN, ramp_start, ramp_step
from shared.dpram import Command
from shared.servo_states import ServoState
from tests.dsp_node.lockstep import min_jerk, run

DT = 1e-3


def ramp(v0, a0, decel, jerk, m=None, force_step=0.0, max_steps=20_000):
    """The ramp run to rest: positions, rates, accelerations (n + 1, 6) from the start, and
    the plan (ramp_start's; ``m`` the mass matrix, ``force_step`` its bound, 0: none)."""
    p, v, a = np.zeros(6), np.array(v0, float), np.array(a0, float)
    peak, plan = np.zeros(6), np.zeros(R_N_PLAN, np.int64)
    m = np.eye(6) if m is None else np.ascontiguousarray(m, float)
    ramp_start(v, a, decel, jerk, m, force_step, DT, peak, plan)
    planned = plan.copy()
    rows = [(p.copy(), v.copy(), a.copy())]
    for _ in range(max_steps):
        moving = ramp_step(p, v, a, peak, plan, DT)
        rows.append((p.copy(), v.copy(), a.copy()))
        if not moving:
            break
    else:
        raise AssertionError(f"no rest after {max_steps} steps")
    return (*(np.array(c) for c in zip(*rows, strict=True)), planned)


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
                            (0.01, 20.0, 1000.0), (0.073, 20.0, 1000.0)):
        p, v, _, _ = ramp([v0, -v0 / 2, 0, 0, 0, 0], np.zeros(6), decel, jerk)
        t = np.arange(len(v)) * DT
        want = np.array([reference_rate(v0, decel, jerk, x) for x in t])
        # The plan's phases are whole ticks: a boundary up to a tick off the closed form's.
        peak = min(decel, math.sqrt(v0 * jerk))
        assert np.abs(v[:, 0] - want).max() <= peak * DT, (v0, decel, jerk)
        d = reference_distance(v0, decel, jerk)
        assert abs(p[-1, 0] - d) <= 2 * v0 * DT, (p[-1, 0], d)
        assert abs(p[-1, 1] + d / 2) <= 2 * v0 * DT      # the slower leg: half the way
        assert np.allclose(v[:, 1], -v[:, 0] / 2)          # along the path, every tick


def test_a_stop_at_rest_plans_nothing():
    _, v, a, plan = ramp(np.zeros(6), np.zeros(6), 20.0, 1000.0)
    assert len(v) == 2 and not v.any() and not a.any()
    assert plan[R_N] == plan[R_HELD] == plan[R_DONE] == 0


def test_no_step_is_taken_past_the_plan():
    p, v, a = np.zeros(6), np.full(6, 0.1), np.zeros(6)
    peak, plan = np.full(6, -5.0), np.array([3, 0, 6], np.int64)     # done: 2 x 3 + 0
    assert not ramp_step(p, v, a, peak, plan, DT)
    assert not p.any() and not a.any() and (v == 0.1).all()


# No subnormal rates or accelerations: their products underflow to 0 (a plan that moves
# nothing measurable, a sign lost), which no controller's setpoint holds.
starts = st.lists(st.floats(-1.25, 1.25, allow_subnormal=False), min_size=6, max_size=6)
accs = st.lists(st.floats(-20.0, 20.0, allow_subnormal=False), min_size=6, max_size=6)


@settings(max_examples=200, deadline=None)
@given(v0=starts, a0=accs, decel=st.floats(1.0, 40.0), jerk=st.floats(50.0, 5000.0))
def test_the_ramp_stops_within_its_limits(v0, a0, decel, jerk):
    a0 = np.clip(a0, -decel, decel)
    _, v, a, _ = ramp(v0, a0, decel, jerk)
    assert not v[-1].any() and not a[-1].any()
    for j in range(6):
        # The jerk within the limit (the last step to rest included), the deceleration
        # within the limit.
        assert np.abs(np.diff(a[:, j])).max() <= jerk * DT * (1 + 1e-9) + 1e-12
        assert np.abs(a[:, j]).max() <= max(decel, abs(a0[j])) * (1 + 1e-9) + 1e-12
        if np.sign(v0[j]) * np.sign(a0[j]) >= 0.0:
            # Not braking already: the rate never reverses and, once the acceleration
            # turned against the motion, falls monotonically to 0.
            sign = np.sign(v0[j]) or np.sign(a0[j]) or 1.0       # the way it moves
            u = sign * v[:, j]
            assert u.min() >= -1e-12, "the rate must not reverse"
            settled = np.flatnonzero(sign * a[:, j] < 0)
            if len(settled):
                assert (np.diff(u[settled[0]:]) <= 1e-12).all(), "monotone to 0"


@settings(max_examples=200, deadline=None)
@given(v0=starts, a0=accs, decel=st.floats(1.0, 40.0), jerk=st.floats(50.0, 5000.0))
def test_every_leg_changes_phase_on_the_same_tick(v0, a0, decel, jerk):
    """The legs' accelerations change their slope (jerk) on the same ticks only, at most
    the plan's three phase boundaries: the force couples the legs through M, and a tick
    where some legs' jerk reverses while the others' does not adds their couplings (before:
    each leg switched on its own tick, 89-130 N a tick in real time against 50-60 N along
    the ramp). All legs end on the same tick."""
    a0 = np.clip(a0, -decel, decel)
    _, v, a, plan = ramp(v0, a0, decel, jerk)
    jerks = np.diff(a, axis=0)                       # (ticks, 6): the change of a each tick
    tol = 1e-9 * jerk * DT + 1e-12
    switch = np.abs(np.diff(jerks, axis=0)) > tol    # where a leg's jerk changed
    ticks = np.flatnonzero(switch.any(axis=1))
    assert len(ticks) <= 3, ticks
    total = 2 * plan[R_N] + plan[R_HELD]
    assert len(v) == total + 1 or (total == 0 and len(v) == 2)
    moved = np.abs(v[:-1]) + np.abs(a[:-1])
    assert (moved.sum(axis=1)[1:] > 0).all() or not np.any(v0) and not np.any(a0)


masses = st.lists(st.floats(-40.0, 40.0), min_size=36, max_size=36)


@settings(max_examples=200, deadline=None)
@given(v0=starts, a0=accs, decel=st.floats(1.0, 40.0), jerk=st.floats(50.0, 5000.0),
       off=masses, step=st.floats(20.0, 500.0))
def test_the_ramps_force_change_a_tick_is_bounded(v0, a0, decel, jerk, off, step):
    """With a force bound the feed-forward's change a tick (M times the change of the
    accelerations) stays within it on every leg and every tick, the jerk and the
    deceleration too; without it the plan is the jerk's alone (never longer)."""
    a0 = np.clip(a0, -decel, decel)
    m = np.array(off).reshape(6, 6)
    m = m @ m.T / 40.0 + np.eye(6) * 20.0                  # symmetric, positive definite
    _, v, a, plan = ramp(v0, a0, decel, jerk, m, step)
    _, _, _, free = ramp(v0, a0, decel, jerk, m, 0.0)
    assert not v[-1].any()
    assert np.abs(np.diff(a, axis=0)).max() <= jerk * DT * (1 + 1e-9) + 1e-12
    assert 2 * plan[R_N] + plan[R_HELD] >= 2 * free[R_N] + free[R_HELD]
    forces = np.abs(np.diff(a, axis=0) @ m.T)          # the first: from the tracking's a0
    # Within the bound, unless none of the RAMP_SEARCH plans looked at fits (a heavy leg
    # braking hard against a bound of a few newtons): then the jerk's own plan.
    assert (forces.max(initial=0.0) <= step * (1 + 1e-6)
            or (plan[:R_DONE] == free[:R_DONE]).all())


def test_the_recorded_hold_switches_every_leg_together():
    """The start of a real-time HOLD (scripts/fault_suite.py --only pc-stall-1000 --keep:
    the tracked setpoint's rates and accelerations at its last RUNNING tick): the legs'
    jerk changes on the plan's boundaries only (before: three legs switched a tick before
    the other three, 88.9 N on leg 5 at the ramp's 9th tick)."""
    v0 = np.array([-32.09, -84.51, -45.9, -65.83, -79.53, -97.13]) * 1e-3
    a0 = np.array([0.51, 0.59, 0.64, 0.82, 0.71, 0.69])
    _, v, a, plan = ramp(v0, a0, 20.0, 1000.0)
    jerks = np.diff(a, axis=0)
    n, held = plan[R_N], plan[R_HELD]
    assert np.allclose(jerks[:n], jerks[0]) and not jerks[n:n + held].any()
    assert np.allclose(jerks[n + held:], jerks[-1])
    assert np.abs(jerks).max() <= 1000.0 * DT * (1 + 1e-9)
    assert not v[-1].any()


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


def _curved(config, n: int = 400):
    """Two min-jerk moves at once, one in 220 ticks (x, yaw), one in 400 (z, roll): the
    path curves and the legs' accelerations are not in proportion to their rates (on a
    straight move they are, and every leg's stop switched together even before)."""
    dt = config.dsp.period_ns * 1e-9
    fast = min_jerk(220, dt, np.array([0.02, 0.0, 0.0, 0.0, 0.0, 0.03]))
    slow = min_jerk(n, dt, np.array([0.0, 0.0, 0.03, 0.04, 0.0, 0.0]))
    pad = [np.vstack([f, np.repeat(f[-1:] * (i == 0), n - len(f), axis=0)])
           for i, f in enumerate(fast)]
    return tuple(p + s for p, s in zip(pad, slow, strict=True))


def test_hold_on_a_curved_path_ramps_within_the_bound(config):
    """HOLD where the legs accelerate out of proportion with their rates (the real-time
    HOLDs of the paper's trajectory): the force change a tick within 100 N all along the
    ramp, at several points of the path."""
    trajectory = _curved(config)
    for at in (60, 100, 140, 180, 260):
        trace = run(config, n_ticks=at + 150, trajectory=trajectory,
                    events={at: Command.HOLD})
        fb = trace["feedback"]
        tracking = np.abs(np.diff(fb["u_n"][25:at], axis=0)).max()
        ramp = np.abs(np.diff(fb["u_n"][at - 1:], axis=0)).max()
        assert fb["state"][-1] == ServoState.HOLD
        assert ramp <= 100.0, (at, ramp, tracking)

