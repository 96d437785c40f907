"""Settings of the numerical solvers (forward kinematics)."""

from __future__ import annotations

from dataclasses import dataclass

from shared.config._schema import param


@dataclass(frozen=True, eq=False)
class KinematicsSettings:
    """Stopping constants of the Newton-Raphson forward kinematics (eqs. 1-2)."""

    fk_tolerance_m: float = param(1e-10, "m", "converged when every |l(X) - l_measured| is below",
                                  gt=0, lt=1e-3)
    fk_max_iterations: int = param(12, "", "Newton steps before giving up (iteration limit)",
                                   ge=1, le=100)
    # Longer than the default stroke (0.20 m): no converging step lands that far off.
    fk_divergence_limit_m: float = param(0.25, "m", "a Newton step leaving a leg residual above "
                                         "this means diverged", gt=0, le=100.0)
    fk_condition_limit: float = param(1e3, "", "Jacobian 1-norm condition number above this "
                                      "means singular", gt=1, le=1e12)
