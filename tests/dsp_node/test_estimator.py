"""The leg-rate estimators on counts of 2.08 um at 1 kHz: noise and lag against plain
differencing, and what a lag costs in closed loop.

Measured (1 Hz sine of 20 mm, 3.5 s after a 0.5 s settle): differencing 0.87 mm/s of
noise and 0.50 ms of lag; the observer at 80 Hz 0.11 mm/s and no lag when fed l_dd_d, but
3.6 ms of lag (about 2 / omega) without the feed-forward - a low-pass.
"""

from __future__ import annotations

import numpy as np
import pytest

from dsp_node import Differencer, ServoCore, TrackingObserver
from tests.dsp_node.lockstep import run

PERIOD_NS = 1_000_000
COUNT_M = 0.025 / 12000


def _rate_error(est, feed_forward: bool) -> tuple[float, float]:
    """(lag s, noise rms m/s) of ``est`` on a quantised 1 Hz sine of 20 mm."""
    n, dt = 4000, PERIOD_NS * 1e-9
    t = np.arange(n) * dt
    w = 2 * np.pi
    x = 0.6 + 0.02 * np.sin(w * t)
    v, a = 0.02 * w * np.cos(w * t), -0.02 * w * w * np.sin(w * t)
    xq = np.floor(x / COUNT_M) * COUNT_M
    out = np.zeros(n)
    for k in range(n):
        acc = np.full(6, a[k]) if feed_forward else None
        out[k] = est.update(np.full(6, xq[k]), k * PERIOD_NS, acc)[0]
    err, acc = out[500:] - v[500:], a[500:]
    lag = -float(np.dot(err, acc) / np.dot(acc, acc))     # v(t - lag) ~ v - lag a
    return lag, float(np.std(err + lag * acc))


def test_differencing_has_half_a_period_of_lag_and_a_count_of_noise():
    lag, noise = _rate_error(Differencer(PERIOD_NS), False)
    assert lag == pytest.approx(0.5e-3, abs=0.02e-3)
    assert noise == pytest.approx(0.87e-3, rel=0.1)


def test_observer_filters_the_noise_without_lag_when_fed_the_acceleration():
    lag, noise = _rate_error(TrackingObserver(80.0, PERIOD_NS), True)
    assert abs(lag) < 0.02e-3
    assert noise == pytest.approx(0.11e-3, rel=0.15)       # 8 x less than differencing


def test_observer_without_feed_forward_is_a_low_pass_with_lag():
    lag, noise = _rate_error(TrackingObserver(80.0, PERIOD_NS), False)
    assert lag == pytest.approx(2 / (2 * np.pi * 80.0), rel=0.15)   # 3.6 ms measured
    assert noise == pytest.approx(0.11e-3, rel=0.15)


def test_bandwidth_is_checked():
    with pytest.raises(ValueError, match="estimator bandwidth"):
        TrackingObserver(300.0, PERIOD_NS)


class _NoFeedForward(TrackingObserver):
    def update(self, length_m, t_ns, acc_mps2=None):
        return super().update(length_m, t_ns, None)


def test_a_lagging_estimate_multiplies_the_tracking_error(config):
    """In closed loop on the simulated board, the same observer without its feed-forward (a
    low-pass of 3.6 ms lag) doubles the largest tracking error (measured 0.26 -> 0.52 mm)."""
    kw = dict(n_ticks=300, move_ticks=250, target=(0.0, 0.0, 0.03, 0.0, 0.0, 0.05))
    good = run(config, **kw)
    core = ServoCore(config)
    core.estimator = _NoFeedForward(config.control.estimator_bandwidth_hz, PERIOD_NS)
    lagging = run(config, core=core, **kw)
    moving = slice(25, 265)
    e_good = np.abs(good["feedback"]["e_m"][moving]).max()
    e_lag = np.abs(lagging["feedback"]["e_m"][moving]).max()
    assert e_good == pytest.approx(0.264e-3, rel=0.1)
    assert e_lag / e_good == pytest.approx(1.98, rel=0.1)


def test_bandwidth_beyond_a_fifth_of_the_servo_rate_is_clipped():
    """A slower servo still loads and runs: the observer uses a fifth of its rate at most."""
    from shared.config import load_config

    cfg = load_config(overrides=["dsp.period_ns=2000000", "control.estimator_bandwidth_hz=150"])
    assert ServoCore(cfg).estimator.omega == pytest.approx(2 * np.pi * 100.0)
