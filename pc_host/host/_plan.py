"""The run plan: approach, settle, the trajectory, a stop at rest; pure functions of time.

A run never steps. From the platform's present pose (at rest) a quintic joins the
trajectory's state (pose, rate and acceleration) where tracking starts, within a share of the
actuator's limits; where that state is at rest the platform settles there before tracking.
After the trajectory a quintic brings a moving end to rest (none is needed if it ends at
rest), then it settles again. ``step=True`` feeds the trajectory as printed from its time 0
(the paper's eq. 10 steps by 28 mm at 0.2 s: a step test).
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from pc_host.trajectory import PaperTrajectory, Trajectory, TrajectorySample
from pc_host.trajectory._paper import WINDOW_END_S, WINDOW_START_S
from shared.config import Config
from shared.kinematics import Kinematics

# A state whose rate and acceleration are below these is at rest (m/s or rad/s, and /s^2).
REST_RATE = 1e-9
REST_ACC = 1e-7
# The approach's duration grows by this factor until its legs are within the limits.
_GROW = 1.25
_MAX_MOVE_S = 20.0
_CHECK_POINTS = 1001   # the quintic seen at T / 1000 steps (its peaks are smooth)
_MIN_MOVE_S = 0.5   # s: gentle enough for the servo's tracking error to stay small


class Phase(enum.IntEnum):
    """What a setpoint is for (published in the PC's status beside the tick ranges)."""

    APPROACH = 1    # from the present pose to the trajectory's start
    SETTLE = 2      # holding at rest at the trajectory's start
    TRACK = 3       # the trajectory itself
    FINISH = 4      # bringing a moving end to rest and settling there
    REJOIN = 5      # after a HOLD: from where the platform stands back onto the plan


def quintic(t: np.ndarray, T: float, start: tuple, end: tuple) -> tuple[np.ndarray, ...]:
    """The quintic on [0, T] from ``start`` to ``end`` states (pose, rate, acc), each (6,):
    the minimum-jerk path with those boundary values. t (N,) s -> (pose, rate, acc) (N, 6)."""
    p0, v0, a0 = (np.asarray(x, float) for x in start)
    p1, v1, a1 = (np.asarray(x, float) for x in end)
    h = p1 - p0
    c3 = (20 * h - (8 * v1 + 12 * v0) * T - (3 * a0 - a1) * T**2) / (2 * T**3)
    c4 = (-30 * h + (14 * v1 + 16 * v0) * T + (3 * a0 - 2 * a1) * T**2) / (2 * T**4)
    c5 = (12 * h - 6 * (v1 + v0) * T + (a1 - a0) * T**2) / (2 * T**5)
    s = np.clip(t, 0.0, T)[:, None]
    pose = p0 + s * (v0 + s * (a0 / 2 + s * (c3 + s * (c4 + s * c5))))
    rate = v0 + s * (a0 + s * (3 * c3 + s * (4 * c4 + s * 5 * c5)))
    acc = a0 + s * (6 * c3 + s * (12 * c4 + s * 20 * c5))
    return pose, rate, acc


@dataclass(frozen=True)
class _Segment:
    phase: Phase
    start_s: float          # plan time of the segment's start
    duration_s: float
    kind: str               # "quintic", "hold" or "trajectory"
    a: tuple = ()           # quintic: start state; hold: (pose,); trajectory: (traj, t0)
    b: tuple = ()           # quintic: end state


def _at_rest(s: TrajectorySample) -> bool:
    return bool(np.abs(s.pose_rate).max() < REST_RATE and np.abs(s.pose_acc).max() < REST_ACC)


def _state(s: TrajectorySample) -> tuple:
    return s.pose[0], s.pose_rate[0], s.pose_acc[0]


def move_duration(kin: Kinematics, config: Config, start: tuple,
                  end_of: Callable[[float], tuple]) -> tuple[float, tuple]:
    """(T, end state) of the shortest quintic (s, grown by 25 % steps) from ``start`` to
    ``end_of(T)`` whose leg accelerations, sampled at 1001 points, stay within
    ``host.approach_margin`` of the actuator's limit and leg speeds within that share of the
    speed limit (or within the start's own, where that is higher: a moving start)."""
    act, margin = config.actuator, config.host.approach_margin
    _, ld0, ldd0 = kin.leg_motion(*start)
    v_max = max(margin * act.speed_max_mps, float(np.abs(ld0).max()))
    a_max = max(margin * act.acceleration_max_mps2, float(np.abs(ldd0).max()))
    end = end_of(_MIN_MOVE_S)
    dl = float(np.abs(kin.leg_lengths(end[0]) - kin.leg_lengths(start[0])).max())
    T = max(_MIN_MOVE_S, 1.875 * dl / v_max, math.sqrt(5.7735 * dl / a_max))
    while True:
        end = end_of(T)
        if T >= _MAX_MOVE_S:
            break   # the whole plan's check (spm check's) refuses it if it is not feasible
        t = np.linspace(0.0, T, _CHECK_POINTS)
        _, ld, ldd = kin.leg_motion(*quintic(t, T, start, end))
        if np.abs(ld).max() <= v_max * (1 + 1e-9) and np.abs(ldd).max() <= a_max:
            break
        T = min(T * _GROW, _MAX_MOVE_S)
    return T, end


def tracking_window(traj: Trajectory) -> tuple[float, float]:
    """The span of ``traj`` that is tracked (s): eq. (10)'s window for ``paper`` (outside it
    the printed trajectory is zero and steps at its edges), the whole span otherwise."""
    if isinstance(traj, PaperTrajectory):
        return WINDOW_START_S, min(WINDOW_END_S, traj.duration_s)
    return 0.0, traj.duration_s


class RunPlan:
    """The whole run as one trajectory of plan time (s, 0 at the first setpoint).

    ``duration_s`` tracks only that much of the trajectory's window (a moving end is still
    brought to rest). Satisfies the ``Trajectory`` protocol, so ``spm check``'s
    ``check_trajectory`` takes it; ``segments`` and ``phase_span`` give the phases' spans.
    """

    name = "run"
    highest_frequency_hz = 0.0

    def __init__(self, traj: Trajectory, present_pose: np.ndarray, config: Config,
                 kin: Kinematics, step: bool = False, duration_s: float | None = None):
        self.trajectory = traj
        settle = config.host.settle_s
        segs: list[_Segment] = []
        t = 0.0

        def add(phase, duration, kind, a=(), b=()):
            nonlocal t
            if duration > 0:
                segs.append(_Segment(phase, t, duration, kind, a, b))
                t += duration

        rest = np.zeros(6)
        if step:
            t0, t1 = 0.0, traj.duration_s
        else:
            t0, t1 = tracking_window(traj)
        if duration_s is not None:      # track only the first duration_s of the window
            t1 = min(t1, t0 + max(0.0, duration_s))
        if not step:
            first = traj.sample(t0)
            here = (np.asarray(present_pose, float), rest, rest)
            T, there = move_duration(kin, config, here, lambda T: _state(first))
            add(Phase.APPROACH, T, "quintic", here, there)
            if _at_rest(first):
                add(Phase.SETTLE, settle, "hold", (first.pose[0],))
        add(Phase.TRACK, t1 - t0, "trajectory", (traj, t0))
        last = traj.sample(t1)
        end = _state(last)
        if not _at_rest(last):
            p, v, a = end
            # Half the distance a constant speed v would cover in T: the stop does not reverse.
            T, stop = move_duration(kin, config, end,
                                    lambda T: (p + v * T / 2, rest, rest))
            add(Phase.FINISH, T, "quintic", end, stop)
            end = stop
        add(Phase.FINISH, settle, "hold", (end[0],))
        self.segments = tuple(segs)
        self.duration_s = t

    def rejoined(self, present_pose: np.ndarray, at_s: float, config: Config,
                 kin: Kinematics) -> RunPlan:
        """The plan after a HOLD at plan time ``at_s`` (s), the platform at rest at
        ``present_pose`` (6,): a REJOIN quintic from there to this plan's state at ``at_s``
        (pose, rate, acceleration: no step where it joins; the approach's duration rule),
        then the remainder of this plan from ``at_s`` on, shifted later by the quintic's
        duration (its phases kept). Plan time 0 is the new plan's first setpoint."""
        at_s = min(max(0.0, float(at_s)), self.duration_s)
        rest = np.zeros(6)
        here = (np.asarray(present_pose, float), rest, rest)
        T, there = move_duration(kin, config, here, lambda T: _state(self.sample(at_s)))
        segs = [_Segment(Phase.REJOIN, 0.0, T, "quintic", here, there)]
        for s in self.segments:
            end = s.start_s + s.duration_s
            if end <= at_s and s is not self.segments[-1]:
                continue
            first = max(s.start_s, at_s)     # this segment's remainder, from its plan time
            # T + (first - at_s): the remainder's first segment begins at T exactly
            segs.append(_Segment(s.phase, T + (first - at_s), max(0.0, end - first),
                                 "trajectory", (self, first)))
        plan = object.__new__(RunPlan)
        plan.trajectory = self.trajectory
        plan.segments = tuple(segs)
        plan.duration_s = T + max(0.0, self.duration_s - at_s)
        return plan

    def phase_span(self, phase: Phase) -> tuple[float, float] | None:
        """(first, end) plan times of ``phase``, s, or None if the plan has none of it."""
        spans = [(s.start_s, s.start_s + s.duration_s) for s in self.segments
                 if s.phase is phase]
        return (spans[0][0], spans[-1][1]) if spans else None

    def final_hold_s(self) -> float | None:
        """The plan time (s) its last segment, a hold at rest, begins; None if the plan
        does not end in one."""
        last = self.segments[-1] if self.segments else None
        return last.start_s if last is not None and last.kind == "hold" else None

    def feature_times(self) -> np.ndarray:
        """The segments' joins (s)."""
        return np.array([s.start_s for s in self.segments] + [self.duration_s])

    def sample(self, t_s: np.ndarray | float) -> TrajectorySample:
        """Pose, rate and acceleration at plan times ``t_s`` (s; scalar or (N,)); after the
        end, the final hold."""
        t = np.atleast_1d(np.asarray(t_s, dtype=float))
        pose, rate, acc = (np.zeros((t.size, 6)) for _ in range(3))
        # Each time to the last segment begun by then (before the first: the first), so that
        # no time falls between two segments whatever the rounding of their joins: one that
        # did came out as the zero pose (a rejoin's remainder began 2e-16 s after the
        # REJOIN's end, and the tick on the join got every leg at its neutral length: a
        # 22.9 mm setpoint step, FOLLOWING_ERROR). Past its end, a segment holds its end.
        starts = np.array([s.start_s for s in self.segments])
        which = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(starts) - 1)
        for i, s in enumerate(self.segments):
            mask = which == i
            if not mask.any():
                continue
            local = t[mask] - s.start_s
            if s.kind == "hold":
                pose[mask] = s.a[0]
            elif s.kind == "quintic":
                pose[mask], rate[mask], acc[mask] = quintic(local, s.duration_s, s.a, s.b)
            else:
                traj, t0 = s.a
                x = traj.sample(t0 + np.minimum(local, s.duration_s))
                pose[mask], rate[mask], acc[mask] = x.pose, x.pose_rate, x.pose_acc
        return TrajectorySample(t_s=t, pose=pose, pose_rate=rate, pose_acc=acc)
