"""The config's geometry and platform defaults come from the one geometry and body model."""

from __future__ import annotations

import numpy as np
import pytest

from shared import geometry as geo
from shared.config import Platform, load_config
from shared.errors import ConfigError

# Twisted by 90 deg about z, the default platform is singular at neutral; short of that by
# these angles (rad) its neutral Jacobian has a 1-norm condition of 1.10e6 and 0.90e6 (2-norm
# condition 0.89e6 and 0.73e6). The legs grow to 0.81 m there, hence the longer stroke; the
# FK's limit is raised so that only the geometry's own rule speaks.
_ABOVE_BOUND_RAD, _BELOW_BOUND_RAD = 1.01e-5, 1.24e-5


def _twisted(config, short_of_90_deg_rad: float) -> list[str]:
    phi = np.pi / 2 - short_of_90_deg_rad
    rz = np.array([[np.cos(phi), -np.sin(phi), 0.0], [np.sin(phi), np.cos(phi), 0.0],
                   [0.0, 0.0, 1.0]])
    joints = config.geometry.platform_joints_m @ rz.T
    return [f"geometry.platform_joints_m={joints.tolist()}", "geometry.leg_length_max_m=0.85",
            "kinematics.fk_condition_limit=1e7"]


def test_a_near_singular_neutral_pose_is_judged_by_the_fks_1_norm_condition(config):
    with pytest.raises(ConfigError) as info:
        load_config(None, _twisted(config, _ABOVE_BOUND_RAD))
    (problem,) = info.value.problems
    assert problem.key == "geometry.base_joints_m, platform_joints_m"
    assert "a singular neutral pose (Jacobian condition 1.1e+06)" in problem.found
    # Its 2-norm condition is below the bound: only the 1-norm rejects it. A little further
    # from the singularity, below the bound in the 1-norm too, the layout is accepted.
    jac = load_config(None, _twisted(config, _BELOW_BOUND_RAD)).geometry.neutral_jacobian()
    assert geo.condition_number(jac) == pytest.approx(0.898e6, rel=1e-3)
    assert np.linalg.cond(jac) < geo.condition_number(jac) < 1e6


def test_the_nominal_platform_is_the_plate_with_74_kg_on_axis():
    # Worked by hand from the parts: 15 kg disc r 0.25 m, 0.03 m thick, centre 0.015 m below
    # O_u; 74 kg solid cylinder r 0.20 m, h 0.30 m, centre 0.15 m above O_u.
    com_z = (74 * 0.15 - 15 * 0.015) / 89
    ixx = (15 * (3 * 0.25**2 + 0.03**2) / 12 + 15 * (com_z + 0.015) ** 2
           + 74 * (3 * 0.20**2 + 0.30**2) / 12 + 74 * (0.15 - com_z) ** 2)
    izz = 15 * 0.25**2 / 2 + 74 * 0.20**2 / 2
    p = Platform()
    assert p.mass_kg == 89.0
    # Rounded to 1e-6 by the body model: half of that is the margin.
    assert np.allclose(p.com_m, [0.0, 0.0, com_z], rtol=0, atol=5e-7)
    assert np.allclose(p.inertia_kgm2, np.diag([ixx, ixx, izz]), rtol=0, atol=5e-7)
