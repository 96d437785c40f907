"""The machine: geometry, inertias and actuator of the 6-6 platform, with their defaults.

The defaults describe the paper's machine (section 4: 74 kg payload, 200 W servo, 25 mm lead)
on an assumed geometry: base joints on r = 0.40 m, platform joints on r = 0.25 m, in pairs
20 deg apart, neutral height 0.55 m, strokes 0.51-0.71 m; the platform's mass, COM and inertia
are computed from its parts (``_bodies.payload_platform``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from shared import geometry
from shared.config._bodies import payload_platform
from shared.config._layout import paired_hexapod_joints
from shared.config._schema import param, section
from shared.errors import Problem

_BASE, _PLATFORM = paired_hexapod_joints()

# Moving mass: the default plate with the paper's 74 kg payload on its axis.
_PLATFORM_BODY = payload_platform(74.0)
# A neutral Jacobian whose condition number (shared.geometry's 1-norm measure) reaches this
# is singular for the config: the bound asks only for full rank in floating point, far above
# any usable machine (the default: 26.6) and far below a truly singular J (~1e16 or inf).
# The 2-norm condition (this rule's measure before there was one) is within a factor 6 of
# the 1-norm one for a 6x6 matrix, so the bound keeps its meaning: only layouts within that
# factor of it change side (tests/shared/test_config_geometry.py has one).
_SINGULAR_CONDITION = 1e6
# Upper bounds of the magnitudes: generous (the largest hexapods, flight-simulator motion
# bases, are a few metres across and carry about 20 t) but finite, so that every square and
# product of them stays far from overflow and a typo of 1e300 is refused as such.
LENGTH_MAX_M = 100.0
MASS_MAX_KG = 1e6
INERTIA_MAX_KGM2 = 1e8
FORCE_MAX_N = 1e7


def _fmt(a: np.ndarray) -> str:
    return np.array2string(np.asarray(a), precision=4, separator=", ")


@dataclass(frozen=True, eq=False)
class Geometry:
    """Joint coordinates and leg strokes."""

    base_joints_m: np.ndarray = param(_BASE, "m", "base joint centres, base frame, z up",
                                      shape=(6, 3), ge=-LENGTH_MAX_M, le=LENGTH_MAX_M)
    platform_joints_m: np.ndarray = param(
        _PLATFORM, "m", "platform joint centres, platform frame at O_u", shape=(6, 3),
        ge=-LENGTH_MAX_M, le=LENGTH_MAX_M)
    neutral_height_m: float = param(0.55, "m", "height of O_u above the base frame at neutral",
                                    gt=0, le=LENGTH_MAX_M)
    leg_length_min_m: float = param(0.51, "m", "shortest leg (joint centre to joint centre)", gt=0,
                                    le=LENGTH_MAX_M)
    leg_length_max_m: float = param(0.71, "m", "longest leg (joint centre to joint centre)", gt=0,
                                    le=LENGTH_MAX_M)

    def leg_lengths_m(self, pose: np.ndarray | None = None) -> np.ndarray:
        """Leg lengths (6,) or (..., 6), m, at ``pose`` (6,) or (..., 6) (default: neutral).

        ``shared.geometry``'s closed-form inverse kinematics (plain numpy), for validation and
        set-up; the compiled one for the hot path is ``shared.kinematics``.
        """
        return geometry.leg_lengths(self, np.zeros(6) if pose is None else pose)

    def neutral_leg_directions(self) -> np.ndarray:
        """Unit vectors n0_i (6, 3) from each base joint to its platform joint at neutral."""
        return geometry.neutral_directions(self)

    def neutral_jacobian(self) -> np.ndarray:
        """J (6, 6) at neutral, rows [n0_i, a_i x n0_i] (the pose and twist forms agree there)."""
        return geometry.jacobian(self, np.zeros(6))

    def stroke_problems(self, key: str, pose: np.ndarray, whose: str) -> list[Problem]:
        """A Problem for ``key`` if a leg of ``pose`` lies outside this geometry's stroke."""
        lengths = self.leg_lengths_m(pose)
        lo, hi = self.leg_length_min_m, self.leg_length_max_m
        outside = np.flatnonzero(geometry.outside_stroke(lengths, lo, hi))
        if not outside.size:
            return []
        found = ", ".join(f"leg {i + 1} {lengths[i]:.4g} m" for i in outside)
        return [Problem(key, f"a pose with leg lengths {found}",
                        f"every leg within the stroke {lo:g}..{hi:g} m of {whose}")]

    def _check(self) -> list[Problem]:
        problems = []
        for name in ("base_joints_m", "platform_joints_m"):
            pts = getattr(self, name)
            d = np.linalg.norm(pts[:, None, :] - pts[None, :, :], axis=2)
            i, j = np.triu_indices(6, 1)
            k = int(np.argmin(d[i, j]))
            if d[i[k], j[k]] < 1e-3:
                problems.append(Problem(
                    name, f"joints {i[k] + 1} and {j[k] + 1} {d[i[k], j[k]] * 1e3:.3g} mm apart",
                    "six distinct joints (at least 1 mm apart)"))
        if self.leg_length_min_m >= self.leg_length_max_m:
            problems.append(Problem("leg_length_min_m, geometry.leg_length_max_m",
                                    f"{self.leg_length_min_m:g} m and {self.leg_length_max_m:g} m",
                                    "leg_length_min_m < leg_length_max_m"))
        lengths = self.leg_lengths_m()
        outside = np.flatnonzero(geometry.outside_stroke(
            lengths, self.leg_length_min_m, self.leg_length_max_m, strict=True))
        if outside.size and not problems:  # an empty stroke says it all
            found = ", ".join(f"leg {i + 1} {lengths[i]:.6g} m" for i in outside)
            problems.append(Problem(
                "neutral_height_m", f"neutral leg lengths {found} (from the joints and this)",
                f"strictly between leg_length_min_m = {self.leg_length_min_m:g} m and "
                f"leg_length_max_m = {self.leg_length_max_m:g} m"))
        if not problems:
            n = self.neutral_leg_directions()
            # The universal joint's first axis is e_z x n0 (shared.geometry): undefined for
            # a vertical leg, and a vertical leg at neutral is a poor design anyway.
            vertical = np.flatnonzero(np.hypot(n[:, 0], n[:, 1]) < 1e-3)
            if vertical.size:
                problems.append(Problem(
                    "", f"leg {vertical[0] + 1} vertical at neutral (within 1 mrad)",
                    "no vertical leg at neutral (base and platform joint of a leg apart in xy)"))
                return problems
            # The neutral pose must not be a singular configuration (_SINGULAR_CONDITION).
            cond = geometry.condition_number(self.neutral_jacobian())
            if not cond < _SINGULAR_CONDITION:
                problems.append(Problem("base_joints_m, platform_joints_m",
                                        f"a singular neutral pose (Jacobian condition {cond:.3g})",
                                        "a layout whose neutral Jacobian has full rank"))
        return problems


def _check_inertia(key: str, inertia: np.ndarray) -> list[Problem]:
    """A physically possible inertia tensor: symmetric, positive definite, triangle inequality."""
    scale = max(float(np.max(np.abs(inertia))), 1e-12)
    if np.max(np.abs(inertia - inertia.T)) > 1e-9 * scale:
        return [Problem(key, _fmt(inertia), "a symmetric 3x3 matrix")]
    eig = np.linalg.eigvalsh(inertia)
    if eig[0] <= 0:
        return [Problem(key, f"eigenvalues {_fmt(eig)}", "a positive definite matrix")]
    if eig[0] + eig[1] < eig[2] * (1 - 1e-9):
        return [Problem(key, f"principal moments {_fmt(eig)}",
                        "principal moments that satisfy I1 + I2 >= I3 (a real body)")]
    return []


@dataclass(frozen=True, eq=False)
class Platform:
    """The moving platform with its payload, as one rigid body."""

    mass_kg: float = param(_PLATFORM_BODY["mass_kg"], "kg", "plate plus payload", gt=0,
                          le=MASS_MAX_KG)
    com_m: np.ndarray = param(_PLATFORM_BODY["com_m"], "m", "COM from O_u, platform frame",
                              shape=(3,), ge=-LENGTH_MAX_M, le=LENGTH_MAX_M)
    inertia_kgm2: np.ndarray = param(_PLATFORM_BODY["inertia_kgm2"], "kg m^2",
                                     "about the COM, platform axes", shape=(3, 3),
                                     ge=-INERTIA_MAX_KGM2, le=INERTIA_MAX_KGM2)

    def _check(self) -> list[Problem]:
        return _check_inertia("inertia_kgm2", self.inertia_kgm2)


def _check_axisymmetric(body) -> list[Problem]:
    """Principal moments (axial, transverse, transverse) of a real body: 2 It >= Ia."""
    if 2 * body.inertia_transverse_kgm2 < body.inertia_axial_kgm2 * (1 - 1e-9):
        return [Problem("", f"axial {body.inertia_axial_kgm2:g} kg m^2 and transverse "
                        f"{body.inertia_transverse_kgm2:g} kg m^2",
                        "inertias of a real body: 2 x transverse >= axial")]
    return []


@dataclass(frozen=True, eq=False)
class Cylinder:
    """The leg's outer body, on a universal joint at the base (it does not spin about its axis)."""

    mass_kg: float = param(3.0, "kg", ge=0, le=MASS_MAX_KG)
    com_from_base_joint_m: float = param(0.15, "m", "along the leg from the base joint", ge=0,
                                         le=LENGTH_MAX_M)
    # A steel tube of ~0.04 m radius and 0.30 m length.
    inertia_axial_kgm2: float = param(0.0024, "kg m^2", "about the leg axis, at the COM", ge=0,
                                      le=INERTIA_MAX_KGM2)
    inertia_transverse_kgm2: float = param(0.0237, "kg m^2",
                                           "about a normal to the axis, at the COM", ge=0,
                                           le=INERTIA_MAX_KGM2)

    def _check(self) -> list[Problem]:
        return _check_axisymmetric(self)


@dataclass(frozen=True, eq=False)
class Rod:
    """The leg's inner body, sliding in the cylinder, spherical joint at the platform."""

    mass_kg: float = param(1.5, "kg", ge=0, le=MASS_MAX_KG)
    com_from_platform_joint_m: float = param(0.15, "m", "along the leg from the platform joint",
                                             ge=0, le=LENGTH_MAX_M)
    # A steel rod of ~0.015 m radius and 0.30 m length.
    inertia_axial_kgm2: float = param(0.000169, "kg m^2", "about the leg axis, at the COM",
                                      ge=0, le=INERTIA_MAX_KGM2)
    inertia_transverse_kgm2: float = param(0.01183, "kg m^2",
                                           "about a normal to the axis, at the COM", ge=0,
                                           le=INERTIA_MAX_KGM2)

    def _check(self) -> list[Problem]:
        return _check_axisymmetric(self)


@dataclass(frozen=True, eq=False)
class Leg:
    """Each of the six legs (all alike)."""

    cylinder: Cylinder = section(Cylinder)
    rod: Rod = section(Rod)


@dataclass(frozen=True, eq=False)
class Actuator:
    """Ball-screw actuator of eq. (5): u_a = m_a l_dd + c l_d, plus its drive's ratings."""

    # Rotor (~0.14e-4 kg m^2 for a 200 W servo) + coupling + screw, about 0.30e-4 kg m^2 in
    # all, reflected through the 25 mm lead: J (2 pi / lead)^2 = 1.9 kg.
    reflected_inertia_kg: float = param(1.9, "kg", "m_a: rotating parts seen along the leg", ge=0,
                                        le=MASS_MAX_KG)
    # Screw, nut and bearing viscous friction: 24 N at 0.3 m/s, a tenth of the rated force.
    damping_ns_per_m: float = param(80.0, "N s/m", "c: viscous friction along the leg", ge=0,
                                    le=1e8)
    # Bounded below and the counts per revolution above (int32) so that a leg of LENGTH_MAX_M
    # is a count far inside int64 (2e16 of 9.2e18).
    lead_m: float = param(0.025, "m", "ball-screw lead (travel per motor revolution)",
                          ge=1e-5, le=1.0)
    encoder_counts_per_rev: int = param(12000, "counts/rev", "3000 pulses x 4 (quadrature)", gt=0,
                                        le=2 ** 31 - 1)
    force_rated_n: float = param(240.0, "N", "continuous force", gt=0, le=FORCE_MAX_N)
    force_peak_n: float = param(720.0, "N", "peak force (amplifier saturation)", gt=0,
                                le=FORCE_MAX_N)
    # 3000 rpm (the 200 W servo's rated speed) times the 25 mm lead.
    speed_max_mps: float = param(1.25, "m/s", "highest leg speed the drive is rated for", gt=0,
                                 le=100.0)
    # Peak force over the moving mass a leg carries at neutral (89 kg / 6 + rod + m_a) is
    # about 35 m/s^2 less gravity; 20 m/s^2 leaves margin for the control action.
    acceleration_max_mps2: float = param(20.0, "m/s^2", "highest leg acceleration planned for",
                                         gt=0, le=1e4)

    @property
    def metres_per_count(self) -> float:
        """Leg travel of one encoder count, m (2.083 um for the defaults)."""
        return self.lead_m / self.encoder_counts_per_rev

    def _check(self) -> list[Problem]:
        if self.force_peak_n < self.force_rated_n:
            return [Problem("force_peak_n", f"{self.force_peak_n:g} N",
                            f"at least force_rated_n = {self.force_rated_n:g} N")]
        return []


@dataclass(frozen=True, eq=False)
class World:
    """The surroundings."""

    gravity_mps2: float = param(9.80665, "m/s^2", "acceleration of gravity, along -z", ge=0,
                                 le=100.0)


@dataclass(frozen=True, eq=False)
class Machine:
    """Everything physical about one machine (nominal for the controller, true for the plant)."""

    geometry: Geometry
    platform: Platform
    leg: Leg
    actuator: Actuator
    world: World


MACHINE_SECTIONS: tuple[str, ...] = ("geometry", "platform", "leg", "actuator", "world")
