"""The default machine's moving platform: a plate carrying a payload, as one rigid body.

Both the nominal machine (``[platform]``, the paper's 74 kg payload on-axis) and the default
plant (``[plant.platform]``, 10 % more payload, off-centre) take their mass, COM and inertia
from here, so the two differ only by the payload.
"""

from __future__ import annotations

import numpy as np

# A 15 kg aluminium plate: disc r 0.25 m, 0.03 m thick, just below O_u's plane.
_PLATE_KG, _PLATE_RADIUS_M, _PLATE_THICKNESS_M = 15.0, 0.25, 0.03
# The payload: a solid cylinder r 0.20 m, h 0.30 m, standing on O_u's plane.
_PAYLOAD_RADIUS_M, _PAYLOAD_HEIGHT_M = 0.20, 0.30


def payload_platform(payload_kg: float, offset_m=(0.0, 0.0)) -> dict:
    """Platform keys (``mass_kg``, ``com_m`` (3,) m from O_u, ``inertia_kgm2`` (3, 3) about
    the COM) of the default plate with a payload of ``payload_kg`` whose centre is displaced
    horizontally by ``offset_m`` (2,) from the axis; rounded to 1e-6 of the unit (1 um,
    1 mg, 1e-6 kg m^2), well below what any of them is known to."""
    plate_r2, payload_r2 = _PLATE_RADIUS_M ** 2, _PAYLOAD_RADIUS_M ** 2
    parts = [  # (mass, centre, inertia about own centre)
        (_PLATE_KG, np.array([0.0, 0.0, -_PLATE_THICKNESS_M / 2]),
         np.diag([_PLATE_KG * (3 * plate_r2 + _PLATE_THICKNESS_M ** 2) / 12] * 2
                 + [_PLATE_KG * plate_r2 / 2])),
        (payload_kg, np.array([offset_m[0], offset_m[1], _PAYLOAD_HEIGHT_M / 2]),
         np.diag([payload_kg * (3 * payload_r2 + _PAYLOAD_HEIGHT_M ** 2) / 12] * 2
                 + [payload_kg * payload_r2 / 2])),
    ]
    mass = sum(m for m, _, _ in parts)
    com = sum(m * c for m, c, _ in parts) / mass
    inertia = sum(i + m * (np.dot(c - com, c - com) * np.eye(3) - np.outer(c - com, c - com))
                  for m, c, i in parts)
    return {"mass_kg": round(mass, 6), "com_m": np.round(com, 6).tolist(),
            "inertia_kgm2": np.round(inertia, 6).tolist()}
