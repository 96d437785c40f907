"""An external wrench on the simulated platform (no MuJoCo here: the fault injector schedules
disturbances before the plant exists)."""

from __future__ import annotations

import math

import numpy as np


class Disturbance:
    """A wrench on the platform at its COM (base axes), on for [start_ns, stop_ns) of plant
    time: constant force/torque plus a sinusoidal force (phase 0 at the start)."""

    __slots__ = ("force_n", "torque_nm", "sine_force_n", "omega", "start_ns", "stop_ns")

    def __init__(self, force_n=(0, 0, 0), torque_nm=(0, 0, 0), sine_force_n=(0, 0, 0),
                 sine_frequency_hz=0.0, start_ns=0, duration_ns=0):
        self.force_n = np.asarray(force_n, float).copy()
        self.torque_nm = np.asarray(torque_nm, float).copy()
        self.sine_force_n = np.asarray(sine_force_n, float).copy()
        self.omega = 2.0 * math.pi * float(sine_frequency_hz)
        self.start_ns = int(start_ns)
        self.stop_ns = int(start_ns) + int(duration_ns)

    def add_into(self, t_ns: int, wrench: np.ndarray) -> bool:
        """Add the wrench (6,) [force, torque] at plant time ``t_ns``; False if off."""
        if not self.start_ns <= t_ns < self.stop_ns:
            return False
        wrench[:3] += self.force_n
        if self.omega:
            wrench[:3] += self.sine_force_n * math.sin(self.omega * (t_ns - self.start_ns) * 1e-9)
        wrench[3:] += self.torque_nm
        return True
