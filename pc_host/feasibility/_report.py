"""What the feasibility check found: one ``Finding`` per quantity, in a ``FeasibilityReport``."""

from __future__ import annotations

from dataclasses import dataclass

# The quantities of a report, in its order, with their units.
SHORTEST_LEG = "shortest leg"
LONGEST_LEG = "longest leg"
LEG_SPEED = "peak leg speed"
LEG_ACCELERATION = "peak leg acceleration"
CONDITION = "worst Jacobian condition (1-norm)"
PEAK_FORCE = "peak leg force"
RMS_FORCE = "RMS leg force"
QUANTITIES = (SHORTEST_LEG, LONGEST_LEG, LEG_SPEED, LEG_ACCELERATION, CONDITION, PEAK_FORCE,
              RMS_FORCE)


def format_time(t_s: float) -> str:
    """A time for a message, s: 4 decimals (as the samples of a 1 kHz grid need), more for an
    instant between them (a move's analytic peak at 0.00045 s is not rounded to 0.0004)."""
    short = f"{t_s:.4f}"
    return short if abs(float(short) - t_s) <= 1e-12 * max(1.0, abs(t_s)) else f"{t_s:.7f}"


@dataclass(frozen=True)
class Finding:
    """The worst value of one quantity along the trajectory.

    ``t_s`` is None for a figure of the whole run (the RMS force); ``leg`` is the user's
    leg number 1..6, None for whole-machine quantities. A NaN value is always ``violated``.
    """

    quantity: str
    value: float
    t_s: float | None
    leg: int | None
    limit: float
    unit: str
    violated: bool

    def describe(self) -> str:
        where = f"leg {self.leg}" if self.leg else "the platform"
        when = "over the run" if self.t_s is None else f"at t = {format_time(self.t_s)} s"
        unit = f" {self.unit}" if self.unit else ""
        return (f"{self.quantity} of {where} is {self.value:.6g}{unit} {when}, "
                f"limit {self.limit:.6g}{unit}")


@dataclass(frozen=True)
class FeasibilityReport:
    """Findings (one per ``QUANTITIES``, in that order) and notes (position steps, how the
    trajectory was sampled: never violations).

    ``rate_hz`` and ``samples`` describe the uniform grid that was checked (the end of the
    trajectory included), ``feature_samples`` the extra instants checked besides it (a
    move's peaks, a recording's rows); 0 and 0 for a check of given samples.
    """

    findings: tuple[Finding, ...]
    notes: tuple[str, ...]
    rate_hz: float = 0.0
    samples: int = 0
    feature_samples: int = 0

    @property
    def violations(self) -> tuple[Finding, ...]:
        return tuple(f for f in self.findings if f.violated)

    @property
    def feasible(self) -> bool:
        return not self.violations
