"""The nominal dynamic model, eq. (6): u = M(X) l_ddot + V(X, X_dot) + G(X).

The PC computes it every cycle (``PcCycle``); the DSP computes it once, at the homing pose,
as the model its law runs on until the PC's first arrives: so it lives in ``shared``.

All inertia effects of the moving platform with payload, each leg's cylinder (universal
joint at the base, no spin about its axis) and rod (sliding in it, spherical joint at the
platform), the actuators' reflected inertia and viscous friction (eq. 5) and gravity, in
leg-length coordinates. Derivation: docs/dynamics.md. Public face:

- ``DynamicsModel(machine)``: ``mvg(pose, rate) -> (M, V, G)``, ``forces(pose, rate, acc)``,
  allocation-free ``mvg_into`` / ``forces_into`` for the host loop, batches, ``energy``;
- ``PcCycle(machine, kinematics_settings)``: ``step_into(l_m, l_dot_mps, out, tick)``, the
  PC's whole cycle (warm FK, X_dot, M, V, G) as one compiled call into a dynamics-mailbox
  record (``shared.records.DYNAMICS``);
- ``delay_perturbation(old, new)``: the percentages of the paper's Fig. 3;
- ``summarise_forces``: peak and RMS force per leg against the drive's ratings
  (``ForceAccumulator`` gathers the same figures chunk by chunk);
- ``warm_up()``: load and run every compiled entry point once (each compiles, or loads from
  the cache, at its first call: ``shared.numba_cache.entry``), for ``spm warm-up`` and tests.

The kernels' caches are guarded by ``shared.numba_cache`` (content of every kernel source).
"""

from shared.dynamics._cycle import PcCycle
from shared.dynamics._model import DynamicsModel
from shared.dynamics._perturbation import DelayPerturbation, delay_perturbation
from shared.dynamics._summary import ForceAccumulator, ForceSummary, summarise_forces
from shared.dynamics._warm import warm_up

__all__ = ["DelayPerturbation", "DynamicsModel", "ForceAccumulator", "ForceSummary", "PcCycle",
           "delay_perturbation", "summarise_forces", "warm_up"]
