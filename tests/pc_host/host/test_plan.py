"""The run plan and its setpoints: no step where the approach joins, IK at every tick."""

from __future__ import annotations

import numpy as np
import pytest

from pc_host.host import Phase, RunPlan, plan_ticks, quintic, setpoints
from pc_host.trajectory import load_trajectory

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
