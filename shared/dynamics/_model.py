"""The PC's nominal dynamic model of eq. (6) as a model object: parameters apart from work."""

from __future__ import annotations

import numpy as np

from shared.config import Machine
from shared.dynamics import _assemble as asm
from shared.dynamics._tuples import dyn_model_args, dyn_model_of, dyn_work_buffer
from shared.kernel_args import refused_argument


def _vec6(x, what: str) -> np.ndarray:
    a = np.ascontiguousarray(x, dtype=float)
    if a.shape != (6,):
        raise ValueError(f"{what}: found shape {a.shape}, expected (6,)")
    return a


def _rows6(x, what: str) -> np.ndarray:
    a = np.ascontiguousarray(x, dtype=float)
    if a.ndim != 2 or a.shape[1] != 6:
        raise ValueError(f"{what}: found shape {a.shape}, expected (N, 6)")
    return a


class DynamicsModel:
    """Inverse dynamics of the 6-6 platform in leg-length coordinates, eq. (6):

        u = M(X) l_ddot + V(X, X_dot) + G(X)

    u (N) are the six actuator forces along the legs; M (kg) is symmetric positive definite
    and includes the actuators' reflected inertia m_a; V (N) holds the Coriolis and
    centrifugal terms and the actuators' viscous friction c l_dot; G (N) is gravity.
    Poses X = [x, y, z, alpha, beta, gamma] (m, rad) relative to neutral; X_dot, X_ddot
    are the time derivatives of those six numbers (angle rates, not angular velocity).

    The machine's parameters are fixed at construction (``model``, the kernels' DynModel
    tuple); the work tuple is the instance's own, so one instance must not be used by two
    threads at once. No method reads a clock. At an exactly singular pose (J_t not
    invertible) results are NaN and the ``*_into`` methods return False.
    """

    def __init__(self, machine: Machine):
        self.machine = machine
        self.model = dyn_model_of(machine)
        self._args = dyn_model_args(self.model)  # what the compiled entry points take
        self._buffer = dyn_work_buffer()

    # -- hot path ---------------------------------------------------------------------------

    def mvg_into(self, pose: np.ndarray, pose_rate: np.ndarray, m_out: np.ndarray,
                 v_out: np.ndarray, g_out: np.ndarray) -> bool:
        """M (6,6), V (6,), G (6,) into caller arrays (C-contiguous float64); no allocation.

        ``pose`` and ``pose_rate`` must be C-contiguous float64 (6,) (they may be read-only);
        anything else is a TypeError naming the argument, never a compilation. False at a
        singular pose.
        """
        try:
            return asm.call_mvg(pose, pose_rate, self._args, self._buffer, m_out, v_out, g_out)
        except TypeError:
            raise refused_argument("DynamicsModel.mvg_into", {
                "pose": (pose, (6,)), "pose_rate": (pose_rate, (6,)), "m_out": (m_out, (6, 6)),
                "v_out": (v_out, (6,)), "g_out": (g_out, (6,))}) from None

    def forces_into(self, pose: np.ndarray, pose_rate: np.ndarray, pose_acc: np.ndarray,
                    u_out: np.ndarray) -> bool:
        """Actuator forces u (6,) into a caller array; no allocation. False if singular.

        The arrays as for ``mvg_into``; anything else is a TypeError naming the argument.
        """
        try:
            return asm.call_forces(pose, pose_rate, pose_acc, self._args, self._buffer, u_out)
        except TypeError:
            raise refused_argument("DynamicsModel.forces_into", {
                "pose": (pose, (6,)), "pose_rate": (pose_rate, (6,)),
                "pose_acc": (pose_acc, (6,)), "u_out": (u_out, (6,))}) from None

    # -- convenience ------------------------------------------------------------------------

    def mvg(self, pose, pose_rate) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(M (6,6) kg, V (6,) N, G (6,) N) at one state (new arrays)."""
        m_out, v_out, g_out = np.empty((6, 6)), np.empty(6), np.empty(6)
        self.mvg_into(_vec6(pose, "pose"), _vec6(pose_rate, "pose_rate"), m_out, v_out, g_out)
        return m_out, v_out, g_out

    def mvg_batch(self, poses, pose_rates) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """M (N,6,6), V (N,6), G (N,6) at N states (poses and rates (N,6))."""
        p, v = _rows6(poses, "poses"), _rows6(pose_rates, "pose_rates")
        if p.shape != v.shape:
            raise ValueError(f"mvg_batch: shapes {p.shape} and {v.shape} differ")
        n = p.shape[0]
        m_out, v_out, g_out = np.empty((n, 6, 6)), np.empty((n, 6)), np.empty((n, 6))
        asm.call_mvg_batch(p, v, self._args, self._buffer, m_out, v_out, g_out)
        return m_out, v_out, g_out

    def forces(self, pose, pose_rate, pose_acc) -> np.ndarray:
        """Direct inverse dynamics u(X, X_dot, X_ddot), N: (6,) for one state, (N,6) for N."""
        if np.ndim(pose) == 1:
            u = np.empty(6)
            self.forces_into(_vec6(pose, "pose"), _vec6(pose_rate, "pose_rate"),
                             _vec6(pose_acc, "pose_acc"), u)
            return u
        p = _rows6(pose, "pose")
        v, a = _rows6(pose_rate, "pose_rate"), _rows6(pose_acc, "pose_acc")
        if not p.shape == v.shape == a.shape:
            raise ValueError(f"forces: shapes {p.shape}, {v.shape}, {a.shape} differ")
        u = np.empty_like(p)
        asm.call_forces_batch(p, v, a, self._args, self._buffer, u)
        return u

    def energy(self, pose, pose_rate) -> tuple[float, float]:
        """(kinetic, potential) energy, J, of every body and the actuators' rotating parts.

        Computed body by body along a route of its own (hinge-angle rates of the universal
        joints), for checks of the power balance; potential energy is m g z of each COM in
        the base frame.
        """
        from shared.dynamics._energy import energy

        return energy(self.machine, self.model.frames, _vec6(pose, "pose"),
                      _vec6(pose_rate, "pose_rate"))
