"""The PC's nominal dynamic model, eq. (6): u = M(X) l_ddot + V(X, X_dot) + G(X).

All inertia effects of the moving platform with payload, each leg's cylinder (universal
joint at the base, no spin about its axis) and rod (sliding in it, spherical joint at the
platform), the actuators' reflected inertia and viscous friction (eq. 5) and gravity, in
leg-length coordinates. Derivation: docs/dynamics.md. Public face:

- ``DynamicsModel(machine)``: ``mvg(pose, rate) -> (M, V, G)``, ``forces(pose, rate, acc)``,
  allocation-free ``mvg_into`` / ``forces_into`` for the host loop, batches, ``energy``;
- ``delay_perturbation(old, new)``: the percentages of the paper's Fig. 3;
- ``summarise_forces``: peak and RMS force per leg against the drive's ratings
  (``ForceAccumulator`` gathers the same figures chunk by chunk).
"""

from pathlib import Path

import shared.kinematics.kernels as _shared_kernels
from shared.numba_cache import drop_stale_caches

# These kernels call each other and shared.kinematics.kernels across modules: numba would
# keep stale machine code after a change there (see shared.numba_cache).
_HERE = Path(__file__).parent
drop_stale_caches(_HERE, [*_HERE.glob("*.py"), Path(_shared_kernels.__file__)])

from pc_host.dynamics._model import DynamicsModel  # noqa: E402
from pc_host.dynamics._perturbation import DelayPerturbation, delay_perturbation  # noqa: E402
from pc_host.dynamics._summary import (  # noqa: E402
    ForceAccumulator,
    ForceSummary,
    summarise_forces,
)

__all__ = ["DelayPerturbation", "DynamicsModel", "ForceAccumulator", "ForceSummary",
           "delay_perturbation", "summarise_forces"]
