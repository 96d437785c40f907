"""The [control] and [supervisor] sections: defaults of the paper, validation like every key."""

from __future__ import annotations

import re
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from shared.config import (
    ControlConfig,
    gain_problems,
    load_config,
    loop_radius,
    observer_bandwidth_hz,
)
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


# ---- the law's gains against the discrete loop's stable range (issue 19, part 5) ---------

def _error_growth(lambda_rad_s: float, k_over_so: float, period_ns: int,
                  bandwidth_hz: float, ticks: int = 3000) -> float:
    """|e| after ``ticks`` over |e| at the start, of a unit mass driven by eq. (9) inside
    the boundary layer, its rate from the servo's own observer class fed the planned (zero)
    acceleration, the force held a period: the loop loop_radius describes, simulated."""
    from dsp_node._estimator import TrackingObserver

    t = period_ns * 1e-9
    obs = TrackingObserver(bandwidth_hz, period_ns)
    e, rate = np.full(6, 1e-6), np.zeros(6)
    obs.reset(e, 0)
    for k in range(1, ticks + 1):
        v = obs.update(e, k * period_ns, np.zeros(6))
        a = -lambda_rad_s * v - k_over_so * (v + lambda_rad_s * e)
        e, rate = e + rate * t + 0.5 * a * t * t, rate + a * t
        if abs(e[0]) > 1.0:          # a million times the start: it grows
            return np.inf
    return abs(e[0]) / 1e-6


def test_the_papers_gains_are_well_inside_the_stable_range(config):
    t = config.dsp.period_ns * 1e-9
    c = config.control
    omega = 2 * np.pi * observer_bandwidth_hz(c, config.dsp.period_ns)
    assert loop_radius(c.lambda_rad_s, c.k_n_per_kg / c.s_o_mps, t, omega) < 0.99
    assert gain_problems(c, config.dsp.period_ns) == []


@pytest.mark.parametrize("lam, stable", [(60.0, True), (700.0, True), (800.0, False),
                                         (5000.0, False)])
def test_the_radius_says_what_the_simulated_loop_does(lam, stable):
    grows = _error_growth(lam, 30.0, 1_000_000, 80.0)
    assert (loop_radius(lam, 30.0, 1e-3, 2 * np.pi * 80.0) < 1.0) == stable
    assert (grows < 1.0) == stable, grows


def test_an_unstable_lambda_is_refused_stating_the_bound():
    with pytest.raises(ConfigError) as info:
        load_config(overrides=["control.lambda_rad_s=5000"])
    text = str(info.value)
    bound = float(re.search(r"lambda_rad_s <= ([0-9.]+) rad/s", text).group(1))
    assert "control.lambda_rad_s: found lambda 5000 rad/s" in text and 700 < bound < 800
    # The bound exactly: just below accepted, just above refused.
    load_config(overrides=[f"control.lambda_rad_s={bound * 0.999}"])
    with pytest.raises(ConfigError, match=r"control\.lambda_rad_s"):
        load_config(overrides=[f"control.lambda_rad_s={bound * 1.002}"])


def test_the_bound_moves_with_the_period():
    """A faster loop allows a higher lambda (the observer held at 80 Hz)."""
    load_config(overrides=["control.lambda_rad_s=830", "dsp.period_ns=250000"])
    with pytest.raises(ConfigError, match=r"lambda T <= 0\.2"):
        load_config(overrides=["control.lambda_rad_s=2000", "dsp.period_ns=250000"])


@pytest.mark.parametrize("override", ["control.k_n_per_kg=1000", "control.s_o_mps=1e-300"])
def test_a_switching_gain_too_high_for_the_period_names_k_and_s_o(override):
    with pytest.raises(ConfigError, match=r"control\.k_n_per_kg, control\.s_o_mps: .*"
                                          r"k_n_per_kg / s_o_mps <= [0-9.]+ 1/s"):
        load_config(overrides=[override])


def test_no_switching_gain_is_the_edge_not_unstable():
    """k = 0: no position feedback, the error's integrator at exactly 1: accepted."""
    assert load_config(overrides=["control.k_n_per_kg=0"]).control.k_n_per_kg == 0


@settings(max_examples=60, deadline=None)
@given(lam=st.floats(1e-6, 1e4), s_o=st.floats(1e-300, 100), k=st.floats(0, 1e4),
       bandwidth=st.floats(1e-3, 1e5), period_ns=st.integers(100_000, 100_000_000))
def test_any_gains_in_range_give_a_verdict_never_an_error(lam, s_o, k, bandwidth, period_ns):
    """Every value the keys' ranges allow: stable (no problem) or one problem that states a
    bound, never an exception or a numpy warning."""
    control = ControlConfig(lambda_rad_s=lam, s_o_mps=s_o, k_n_per_kg=k,
                            estimator_bandwidth_hz=bandwidth)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        problems = gain_problems(control, period_ns)
    assert len(problems) <= 1
    if problems:
        assert "expected a stable loop" in str(problems[0])
