"""The DSP's start model (M, V, G at the homing pose) is the PC's cycle's: the same numbers
as the dynamics model's M, V, G of that pose, to the last bit (one compiled dynamics for a
new checkout to compile, not two)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from dsp_node._servo import start_model
from shared.config import load_config
from shared.dynamics import DynamicsModel


@pytest.mark.parametrize("pose", [np.zeros(6), np.array([0.01, -0.02, 0.03, 0.05, -0.04, 0.02])])
def test_the_start_model_is_the_dynamics_models_mvg_at_the_homing_pose(pose):
    config = load_config()
    homing = dataclasses.replace(config.hal.homing, reference_pose=pose)
    config = dataclasses.replace(config, hal=dataclasses.replace(config.hal, homing=homing))
    expected = DynamicsModel(config.machine).mvg(pose, np.zeros(6))
    for got, want in zip(start_model(config), expected, strict=True):
        np.testing.assert_array_equal(got, want)
    assert np.abs(expected[2]).max() > 100          # G holds the weight: not all zeros
