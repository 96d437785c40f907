"""The moving platform as rigid bodies: the default plate and payload, and a payload's change.

The nominal machine's default ``[platform]`` is the default plate carrying the paper's 74 kg
payload (:func:`payload_platform`); the plant's payload departure (``[plant.departures]``)
changes the payload of whatever nominal platform is loaded (:func:`change_payload`), so that
the default plant is the default plate with 10 % more payload, off-centre.

A body is (mass kg, centre (3,) m from O_u in platform axes, inertia (3, 3) kg m^2 about its
centre). Results are rounded to 1e-6 of the unit (1 um, 1 mg, 1e-6 kg m^2), well below what
any of them is known to.
"""

from __future__ import annotations

import numpy as np

# A 15 kg aluminium plate: disc r 0.25 m, 0.03 m thick, just below O_u's plane.
_PLATE_KG, _PLATE_RADIUS_M, _PLATE_THICKNESS_M = 15.0, 0.25, 0.03
# The payload: a solid cylinder r 0.20 m, h 0.30 m, standing on O_u's plane.
_PAYLOAD_RADIUS_M, _PAYLOAD_HEIGHT_M = 0.20, 0.30
PAYLOAD_SHAPE = (f"a solid cylinder r {_PAYLOAD_RADIUS_M:g} m, h {_PAYLOAD_HEIGHT_M:g} m "
                 "standing on O_u's plane")

Body = tuple[float, np.ndarray, np.ndarray]


def _plate() -> Body:
    r2, t = _PLATE_RADIUS_M ** 2, _PLATE_THICKNESS_M
    return (_PLATE_KG, np.array([0.0, 0.0, -t / 2]),
            np.diag([_PLATE_KG * (3 * r2 + t ** 2) / 12] * 2 + [_PLATE_KG * r2 / 2]))


def _payload(payload_kg: float, offset_m=(0.0, 0.0)) -> Body:
    r2, h = _PAYLOAD_RADIUS_M ** 2, _PAYLOAD_HEIGHT_M
    return (payload_kg, np.array([offset_m[0], offset_m[1], h / 2]),
            np.diag([payload_kg * (3 * r2 + h ** 2) / 12] * 2 + [payload_kg * r2 / 2]))


def _moments(body: Body) -> tuple[float, np.ndarray, np.ndarray]:
    """(mass, first moment m c, inertia about O_u): the quantities that add and subtract."""
    m, c, inertia = body
    return m, m * c, inertia + m * (np.dot(c, c) * np.eye(3) - np.outer(c, c))


def _body(m: float, h: np.ndarray, inertia_o: np.ndarray) -> Body:
    c = h / m
    return m, c, inertia_o - m * (np.dot(c, c) * np.eye(3) - np.outer(c, c))


def _combine(plus: list[Body], minus: list[Body] = ()) -> Body:
    total = [0.0, np.zeros(3), np.zeros((3, 3))]
    for sign, bodies in ((1.0, plus), (-1.0, minus)):
        for body in bodies:
            for i, q in enumerate(_moments(body)):
                total[i] = total[i] + sign * q
    return _body(*total)


def _keys(body: Body) -> dict:
    m, c, inertia = body
    return {"mass_kg": round(m, 6), "com_m": np.round(c, 6).tolist(),
            "inertia_kgm2": np.round(inertia, 6).tolist()}


def payload_platform(payload_kg: float, offset_m=(0.0, 0.0)) -> dict:
    """Platform keys (``mass_kg``, ``com_m`` (3,) m from O_u, ``inertia_kgm2`` (3, 3) about
    the COM) of the default plate with a payload of ``payload_kg`` whose centre is displaced
    horizontally by ``offset_m`` (2,) m from the axis."""
    return _keys(_combine([_plate(), _payload(payload_kg, offset_m)]))


def change_payload(platform, payload_kg: float, extra_fraction: float, offset_m) -> dict:
    """Platform keys of ``platform`` (mass_kg, com_m, inertia_kgm2) whose payload of
    ``payload_kg`` (PAYLOAD_SHAPE) is replaced by one ``1 + extra_fraction`` times as heavy
    whose centre is displaced horizontally by ``offset_m`` (2,) m: the rest of the platform
    (whatever it is) is kept. The default platform gives ``payload_platform`` of the new
    payload, to the rounding."""
    nominal = (float(platform.mass_kg), np.asarray(platform.com_m, float),
               np.asarray(platform.inertia_kgm2, float))
    return _keys(_combine([nominal, _payload(payload_kg * (1 + extra_fraction), offset_m)],
                          [_payload(payload_kg)]))
