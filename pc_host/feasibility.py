"""Is a trajectory feasible on this machine? Kinematic limits only, no printing.

``check_trajectory(config, sample)`` compares the legs' motion along a sampled trajectory
with the stroke, the actuator's speed and acceleration and the FK's condition limit, and
notes steps in the commanded position. ``spm check`` renders the report; the host loop can
call it before it starts a job.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pc_host.trajectory import TrajectorySample
from shared.config import Config
from shared.geometry import condition_number, jacobian
from shared.kinematics import Kinematics
from shared.names import leg_label

# A jump between samples this much larger than the trajectory's own rate explains is a step
# in the commanded position (the paper's eq. 10 has two); reported, not a violation.
STEP_TOLERANCE_M = 1e-4


@dataclass(frozen=True)
class Finding:
    """The worst value of one quantity along the trajectory."""

    quantity: str
    value: float
    t_s: float
    leg: int | None  # the user's leg number 1..6, None for whole-machine quantities
    limit: float
    unit: str
    violated: bool

    def describe(self) -> str:
        where = f"leg {self.leg}" if self.leg else "the platform"
        return (f"{self.quantity} of {where} is {self.value:.6g} {self.unit} at "
                f"t = {self.t_s:.4f} s, limit {self.limit:.6g} {self.unit}")


@dataclass(frozen=True)
class FeasibilityReport:
    """Findings (worst shortest and longest leg, speed, acceleration, conditioning, in that
    order) and notes (position steps, not violations)."""

    findings: tuple[Finding, ...]
    notes: tuple[str, ...]

    @property
    def violations(self) -> tuple[Finding, ...]:
        return tuple(f for f in self.findings if f.violated)

    @property
    def feasible(self) -> bool:
        return not self.violations


def check_trajectory(config: Config, sample: TrajectorySample) -> FeasibilityReport:
    """Check ``sample`` (poses, rates, accelerations at N times, m and rad) against the
    stroke, speed, acceleration and condition limits of ``config``."""
    t_s = sample.t_s
    kin = Kinematics(config.geometry)
    l, ld, ldd = kin.leg_motion(sample.pose, sample.pose_rate, sample.pose_acc)
    lo, hi = config.geometry.leg_length_min_m, config.geometry.leg_length_max_m
    act = config.actuator
    findings = [
        _worst("shortest leg", -l, t_s, -lo, "m", sign=-1.0),
        _worst("longest leg", l, t_s, hi, "m"),
        _worst("peak leg speed", np.abs(ld), t_s, act.speed_max_mps, "m/s"),
        _worst("peak leg acceleration", np.abs(ldd), t_s, act.acceleration_max_mps2, "m/s^2"),
    ]
    cond = condition_number(jacobian(config.geometry, sample.pose))
    k = int(np.argmax(cond))
    limit = config.kinematics.fk_condition_limit
    findings.append(Finding("worst Jacobian condition (1-norm)", float(cond[k]), float(t_s[k]),
                            None, limit, "", not cond[k] <= limit))
    return FeasibilityReport(tuple(findings), tuple(_steps(t_s, l, ld)))


def _steps(t_s: np.ndarray, l: np.ndarray, ld: np.ndarray) -> list[str]:
    """Notes on jumps of the legs that their rates do not explain (trapezoidal rule)."""
    if t_s.size < 2:
        return []
    dt = np.diff(t_s)[:, None]
    jump = np.abs(np.diff(l, axis=0) - dt * (ld[1:] + ld[:-1]) / 2.0)
    notes = []
    for k in np.flatnonzero(jump.max(axis=1) > STEP_TOLERANCE_M):
        leg = int(np.argmax(jump[k]))
        notes.append(f"position step between t = {t_s[k]:.4f} and {t_s[k + 1]:.4f} s: "
                     f"leg {leg_label(leg)} jumps {np.diff(l, axis=0)[k, leg] * 1e3:+.3f} mm "
                     "(the servo sees it as a step input)")
    return notes


def _worst(quantity, values, t_s, limit, unit, sign=1.0) -> Finding:
    """The largest of ``values`` (N, 6), or the first NaN (np.argmax stops at NaN)."""
    k, leg = np.unravel_index(int(np.argmax(values)), values.shape)
    value = float(values[k, leg])
    # NaN compares false with everything: "not <=" makes a non-finite value a violation.
    return Finding(quantity, sign * value, float(t_s[k]), leg_label(int(leg)), sign * limit,
                   unit, not value <= limit)
