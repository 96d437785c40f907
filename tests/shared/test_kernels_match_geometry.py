"""The compiled kinematics (the fast path) agree with shared.geometry (the plain one).

Through the public API only, so the kernels' signatures may change underneath. Poses cover
the workspace the FK tests use (kept within the stroke where the solver needs it). The two
compute the same formulas in a different order and agree to ~2e-16 (lengths, J); 1e-12
(relative for the condition number) leaves room for another summation order, none for a slip.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from shared import geometry as geo
from shared.kinematics import FkStatus, ForwardKinematics

DEG = np.pi / 180.0
TOL = 1e-12

workspace = st.tuples(
    st.floats(-0.08, 0.08), st.floats(-0.08, 0.08), st.floats(-0.06, 0.06),
    st.floats(-10 * DEG, 10 * DEG), st.floats(-10 * DEG, 10 * DEG),
    st.floats(-10 * DEG, 10 * DEG)).map(np.array)


def in_stroke(config, pose) -> bool:
    g = config.geometry
    return not geo.outside_stroke(geo.leg_lengths(g, pose), g.leg_length_min_m,
                                  g.leg_length_max_m).any()


@settings(max_examples=200, deadline=None)
@given(workspace)
def test_lengths_legs_and_jacobian(config, kin, pose):
    assume(in_stroke(config, pose))
    leg = geo.legs(config.geometry, pose)
    rot, r, n, l = kin.legs(pose)
    for compiled, plain in ((rot, leg.rotation), (r, leg.offsets_m), (n, leg.directions),
                            (l, leg.lengths_m), (kin.leg_lengths(pose), leg.lengths_m),
                            (kin.jacobian(pose), geo.jacobian(config.geometry, pose)),
                            (kin.twist_jacobian(pose),
                             geo.twist_jacobian(leg.offsets_m, leg.directions))):
        assert np.allclose(compiled, plain, rtol=0, atol=TOL)


@settings(max_examples=50, deadline=None)
@given(st.lists(workspace, min_size=1, max_size=20))
def test_batch_lengths_and_leg_rates(config, kin, pose_list):
    poses = np.array(pose_list)
    rates = np.random.default_rng(len(pose_list)).normal(size=poses.shape)
    assert np.allclose(kin.leg_lengths(poses), geo.leg_lengths(config.geometry, poses),
                       rtol=0, atol=TOL)
    _, ld, _ = kin.leg_motion(poses, rates, np.zeros_like(poses))
    move = geo.leg_velocities(geo.legs(config.geometry, poses), geo.platform_twist(poses, rates))
    assert np.allclose(ld, move.rates_mps, rtol=0, atol=TOL)


@settings(max_examples=100, deadline=None)
@given(workspace, workspace)
def test_the_fk_singularity_limit_measures_geometrys_condition(config, kin, target, start):
    # One Newton step from ``start``: the solver judges J(start) alone, SINGULAR above the
    # limit, and below it takes the step (then ITERATION_LIMIT, or CONVERGED if that one step
    # was enough). A limit 1e-12 either side of shared.geometry's condition number of
    # J(start) pins the kernel's measure to it.
    assume(in_stroke(config, target))
    start = target + 1e-3 * (start - target)   # near the target: a sane Newton step
    lengths = kin.leg_lengths(target)
    cond = float(geo.condition_number(geo.jacobian(config.geometry, start)))

    def status(limit):
        s = dataclasses.replace(config.kinematics, fk_max_iterations=1, fk_tolerance_m=1e-15,
                                fk_condition_limit=limit)
        return ForwardKinematics(config.geometry, s).solve_from(lengths, start).status

    assume(np.max(np.abs(kin.leg_lengths(start) - lengths)) > 1e-14)  # not converged at once
    assert status(cond * (1 - TOL)) is FkStatus.SINGULAR
    assert status(cond * (1 + TOL)) in (FkStatus.ITERATION_LIMIT, FkStatus.CONVERGED)
