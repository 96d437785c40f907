"""The [control] and [supervisor] sections: defaults of the paper, validation like every key."""

from __future__ import annotations

import pytest

from shared.config import load_config
from shared.errors import ConfigError


def test_defaults_are_the_papers_gains(config):
    c = config.control
    assert (c.lambda_rad_s, c.s_o_mps, c.k_n_per_kg) == (60.0, 0.05, 1.5)


@pytest.mark.parametrize("override, key", [
    ("control.lambda_rad_s=0", "control.lambda_rad_s"),
    ("control.s_o_mps=-1", "control.s_o_mps"),
    ("control.k_n_per_kg=-0.1", "control.k_n_per_kg"),
    ("control.estimator_bandwidth_hz=0", "control.estimator_bandwidth_hz"),
    ("supervisor.model_max_age_s=0.005", "supervisor.model_max_age_s"),
    ("supervisor.orphan_timeout_s=20", "supervisor.orphan_timeout_s"),
    ("control.gain=1", "control.gain"),
])
def test_bad_values_are_named(override, key):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        load_config(overrides=[override])
