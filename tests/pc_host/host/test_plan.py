"""The run plan and its setpoints: no step where the approach joins, IK at every tick."""

from __future__ import annotations

import numpy as np
import pytest

from pc_host.host import (
    Infeasible,
    Phase,
    RunPlan,
    plan_ticks,
    quintic,
    require_feasible,
    setpoints,
)
from pc_host.trajectory import load_trajectory
from shared.config import load_config

DT = 1e-3


def _jump(plan: RunPlan, t_join: float, h: float = 1e-6) -> tuple[float, float, float]:
    """Largest change of pose, rate and acceleration across ``t_join`` (over 2 h)."""
    a, b = plan.sample(t_join - h), plan.sample(t_join + h)
    return tuple(float(np.abs(getattr(b, f) - getattr(a, f)).max())
                 for f in ("pose", "pose_rate", "pose_acc"))


@pytest.mark.parametrize("spec", ["paper", "paper-smooth", "ptp:x=20mm,T=2"])
def test_the_approach_joins_the_trajectory_without_a_step(config, kin, spec):
    present = np.array([0.004, -0.003, 0.002, 0.01, -0.01, 0.02])
    plan = RunPlan(load_trajectory(spec), present, config, kin)
    assert plan.segments[0].phase is Phase.APPROACH
    s0 = plan.sample(0.0)
    assert np.allclose(s0.pose[0], present, atol=1e-15)
    assert np.abs(s0.pose_rate).max() < 1e-12 and np.abs(s0.pose_acc).max() < 1e-12
    for seg in plan.segments[1:]:
        # Across 2 us, continuous pose, rate and acceleration change by at most jerk * 2 us;
        # the paper's chirp has a jerk of about 2000 m/s^3: 4e-3 m/s^2 across the join.
        dp, dv, da = _jump(plan, seg.start_s)
        assert dp < 1e-6 and dv < 1e-4 and da < 1e-2, (seg.phase, dp, dv, da)


def test_paper_as_printed_steps_only_with_step(config, kin):
    plan = RunPlan(load_trajectory("paper"), np.zeros(6), config, kin, step=True)
    dp, _, _ = _jump(plan, 0.2)
    assert dp > 0.028          # eq. (10): x steps by about 28.3 mm at 0.2 s
    smooth = RunPlan(load_trajectory("paper"), np.zeros(6), config, kin)
    assert max(_jump(smooth, s.start_s)[0] for s in smooth.segments) < 1e-6


def test_the_approach_stays_within_its_share_of_the_limits(config, kin):
    plan = RunPlan(load_trajectory("paper"), np.zeros(6), config, kin)
    a, b = plan.phase_span(Phase.APPROACH)
    s = plan.sample(np.arange(a, b, DT))
    _, ld, ldd = kin.leg_motion(s.pose, s.pose_rate, s.pose_acc)
    m = config.host.approach_margin
    assert np.abs(ldd).max() <= m * config.actuator.acceleration_max_mps2 * (1 + 1e-9)
    assert np.abs(ld).max() <= m * config.actuator.speed_max_mps * (1 + 1e-9)


def test_a_long_approach_is_as_slow_as_its_share_of_the_speed_limit(kin):
    """The speed share binds here (a 0.5 m/s drive, 100 mm below the start: the shortest
    move's 0.5 s would peak at about 0.34 m/s): the approach is stretched until its peak
    leg speed is the share (0.25 m/s), not the whole limit."""
    config = load_config(None, ["actuator.speed_max_mps=0.5"])
    plan = RunPlan(load_trajectory("ptp:x=5mm,T=1"), np.array([0, 0, -0.1, 0, 0, 0.0]),
                   config, kin)
    a, b = plan.phase_span(Phase.APPROACH)
    s = plan.sample(np.arange(a, b, DT / 10))
    _, ld, _ = kin.leg_motion(s.pose, s.pose_rate, s.pose_acc)
    share = config.host.approach_margin * config.actuator.speed_max_mps
    assert np.abs(ld).max() <= share * (1 + 1e-9)
    assert np.abs(ld).max() >= 0.8 * share and b - a > 0.5     # binding: the test can fail


def test_a_rejoin_is_checked_at_every_instant_but_not_for_the_whole_runs_rms_force(kin):
    """The rated (RMS) force is a figure of the whole run, checked before it starts; a
    rejoin's plan is only the remainder (after two resumes of the paper its RMS came to
    240.9 N against 240 N and ended the run): not asked of it. A limit at an instant is."""
    low_rms = load_config(None, ["actuator.force_rated_n=1"])
    plan = RunPlan(load_trajectory("ptp:x=20mm,T=2"), np.zeros(6), low_rms, kin)
    again = plan.rejoined(plan.sample(1.0).pose[0] + 0.001, 1.0, low_rms, kin)
    with pytest.raises(Infeasible, match="RMS leg force"):
        require_feasible(low_rms, again, "the rejoin")
    require_feasible(low_rms, again, "the rejoin", whole_run=False)
    weak = load_config(None, ["actuator.force_rated_n=1", "actuator.force_peak_n=1"])
    with pytest.raises(Infeasible, match="peak leg force") as info:
        require_feasible(weak, again, "the rejoin", whole_run=False)
    assert "RMS" not in str(info.value)


def test_quintic_meets_its_boundary_states():
    rng = np.random.default_rng(1)
    start, end = [tuple(rng.normal(size=(3, 6))) for _ in range(2)]
    p, v, a = quintic(np.array([0.0, 0.7]), 0.7, start, end)
    for got, want in zip((p, v, a), zip(start, end)):
        assert np.allclose(got[0], want[0], atol=1e-12)
        assert np.allclose(got[1], want[1], atol=1e-9)


def test_setpoints_are_ik_of_the_plan_at_their_ticks(config, kin):
    plan = RunPlan(load_trajectory("ptp:x=20mm,T=1"), np.zeros(6), config, kin)
    period = config.dsp.period_ns
    sp = setpoints(plan, kin, period, tick0=1000, first=300, count=200)
    assert sp["tick"].tolist() == list(range(1300, 1500))
    s = plan.sample((sp["tick"] - 1000) * period * 1e-9)
    l, ld, ldd = kin.leg_motion(s.pose, s.pose_rate, s.pose_acc)
    assert np.array_equal(sp["l_d_m"], l)
    assert np.array_equal(sp["l_dot_d_mps"], ld) and np.array_equal(sp["l_dd_d_mps2"], ldd)
    assert plan_ticks(plan, period) == round(plan.duration_s / (period * 1e-9)) + 1


@pytest.mark.parametrize("spec, at_s", [("paper-smooth", 4.0), ("paper", 6.3),
                                        ("ptp:x=20mm,T=2", 0.2)])
def test_a_rejoin_starts_where_the_platform_stands_and_joins_the_remainder_without_a_step(
        config, kin, spec, at_s):
    plan = RunPlan(load_trajectory(spec), np.zeros(6), config, kin)
    stands = plan.sample(at_s).pose[0] + np.array([0.001, -0.0005, 0.0002, 0.002, 0.0, -0.001])
    again = plan.rejoined(stands, at_s, config, kin)
    (rejoin,) = [s for s in again.segments if s.phase is Phase.REJOIN]
    assert again.segments[0] is rejoin and rejoin.start_s == 0.0
    s0 = again.sample(0.0)
    assert np.allclose(s0.pose[0], stands, atol=1e-15)
    assert np.abs(s0.pose_rate).max() < 1e-12 and np.abs(s0.pose_acc).max() < 1e-12
    for seg in again.segments[1:]:
        dp, dv, da = _jump(again, seg.start_s)
        assert dp < 1e-6 and dv < 1e-4 and da < 1e-2, (seg.phase, dp, dv, da)
    # After the rejoin: the plan's remainder from at_s, shifted by the rejoin's duration.
    T = rejoin.duration_s
    t = np.linspace(at_s, plan.duration_s + 0.5, 777)
    a, b = plan.sample(t), again.sample(t - at_s + T)
    for f in ("pose", "pose_rate", "pose_acc"):
        assert np.allclose(getattr(a, f), getattr(b, f), atol=1e-12), f
    assert again.duration_s == pytest.approx(T + plan.duration_s - at_s)
    # Within the approach's share of the actuator's limits, and its phases kept after it.
    s = again.sample(np.arange(0.0, T, DT))
    _, ld, ldd = kin.leg_motion(s.pose, s.pose_rate, s.pose_acc)
    there = plan.sample(at_s)          # the rejoin may be as fast as where it joins
    v0 = np.abs(kin.leg_motion(there.pose, there.pose_rate, there.pose_acc)[1]).max()
    m = config.host.approach_margin
    assert np.abs(ld).max() <= max(m * config.actuator.speed_max_mps, v0) * (1 + 1e-6)
    assert [p.phase for p in again.segments[1:]] == [
        p.phase for p in plan.segments if p.start_s + p.duration_s > at_s]


def test_a_rejoin_of_a_rejoined_plan_keeps_its_remainder(config, kin):
    plan = RunPlan(load_trajectory("ptp:x=20mm,T=2"), np.zeros(6), config, kin)
    once = plan.rejoined(plan.sample(1.0).pose[0], 1.0, config, kin)
    T1 = once.segments[0].duration_s
    twice = once.rejoined(once.sample(T1 + 0.5).pose[0], T1 + 0.5, config, kin)
    T2 = twice.segments[0].duration_s
    t = np.linspace(1.5, plan.duration_s, 300)
    assert np.allclose(plan.sample(t).pose, twice.sample(t - 1.5 + T2).pose, atol=1e-12)


@pytest.mark.parametrize("k", [1839, 1500, 2001, 777, 5003])
def test_a_rejoin_at_a_ticks_plan_time_steps_at_no_tick(config, kin, k):
    """The plan time of a HOLD is a tick's (``_resume``: taken x period): at 1.839 s the
    remainder's join, rounded, began after the REJOIN's end, and the tick on it fell in no
    segment (the zero pose: every leg at its neutral length, a 22.9 mm step)."""
    period = config.dsp.period_ns
    plan = RunPlan(load_trajectory("paper"), np.zeros(6), config, kin)
    at_s = k * period * 1e-9
    stands = plan.sample(at_s).pose[0] + np.array([0.0, 0.0, -1e-4, 0.0, 0.0, 0.0])
    again = plan.rejoined(stands, at_s, config, kin)
    sp = setpoints(again, kin, period, 0, 0, plan_ticks(again, period))
    step = np.abs(np.diff(sp["l_d_m"], axis=0)).max()
    assert step <= config.actuator.speed_max_mps * period * 1e-9 * 1.01, step


def test_a_time_between_two_segments_is_the_earlier_ones_end_never_the_zero_pose(config,
                                                                                  kin):
    from dataclasses import replace

    plan = RunPlan(load_trajectory("ptp:x=20mm,T=2"), np.zeros(6), config, kin)
    segs = list(plan.segments)
    i = next(j for j, s in enumerate(segs) if s.phase is Phase.TRACK)     # ends at x = 20 mm
    join = segs[i + 1].start_s
    segs[i + 1] = replace(segs[i + 1], start_s=join + 1e-9)     # a gap of 1 ns
    plan.segments = tuple(segs)
    inside = plan.sample(join + 0.5e-9)
    end = plan.sample(join - 1e-12)
    assert np.allclose(inside.pose, end.pose, atol=1e-9)
    assert np.abs(inside.pose).max() > 1e-3                      # not the zero pose
