"""compute_report against synthetic telemetry whose answers are known by construction."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pc_host.report import compute_report
from pc_host.report._metrics import TRANSIENT_S
from pc_host.report._report import STEP_SETTLE_S
from tests.pc_host.report.synthetic import N_APPROACH, TRACK_TICKS, synthetic_run

N = N_APPROACH + TRACK_TICKS
TRACK = slice(N_APPROACH, N)
# FK converges to 1e-10 m in every leg: poses agree with their IK source to ~1e-9 m / rad.
FK_ATOL = 1e-8


def quarter_error(amplitude: np.ndarray) -> np.ndarray:
    """An error of ``amplitude`` (6,) on every fourth tick, zero otherwise: RMS a/2, max a."""
    e = np.zeros((N, 6))
    e[::4] = amplitude
    return e


def test_pose_errors_true_and_encoder(config):
    a_enc = np.array([2e-4, -1e-4, 5e-5, 1e-4, -2e-4, 3e-4])
    a_true = np.array([-4e-5, 6e-5, 8e-5, -1e-5, 2e-5, 5e-5])
    e_enc, e_true = quarter_error(a_enc), quarter_error(a_true)
    e_enc[:N_APPROACH] *= 3          # the approach's errors must not reach the tracking
    e_true[:N_APPROACH] *= 3
    rep = compute_report(synthetic_run(config, pose_error_enc=e_enc, pose_error_true=e_true))
    assert rep["ticks"] == TRACK_TICKS and rep["tick_range"] == [N_APPROACH, N - 1]
    np.testing.assert_allclose(rep["pose_error_rms"]["encoder"], np.abs(a_enc) / 2,
                               atol=FK_ATOL)
    np.testing.assert_allclose(rep["pose_error_max"]["encoder"], np.abs(a_enc), atol=FK_ATOL)
    np.testing.assert_allclose(rep["pose_error_rms"]["true"], np.abs(a_true) / 2, atol=FK_ATOL)
    np.testing.assert_allclose(rep["pose_error_max"]["true"], np.abs(a_true), atol=FK_ATOL)
    approach = rep["phases"]["approach"]
    np.testing.assert_allclose(approach["pose_error_max"]["encoder"], 3 * np.abs(a_enc),
                               atol=FK_ATOL)
    np.testing.assert_allclose(approach["pose_error_rms"]["true"], 3 * np.abs(a_true) / 2,
                               atol=FK_ATOL)


def test_leg_errors_are_the_feedback_errors(config):
    run = synthetic_run(config)
    a = np.array([1e-4, -2e-4, 3e-4, 4e-5, -5e-5, 6e-6])
    run.telemetry["feedback"]["e_m"] = quarter_error(a)
    run.telemetry["feedback"]["e_m"][:N_APPROACH] = 1.0      # the approach's: not counted
    rep = compute_report(run)
    np.testing.assert_allclose(rep["leg_error_rms_m"], np.abs(a) / 2, rtol=1e-12)
    np.testing.assert_allclose(rep["leg_error_max_m"], np.abs(a), rtol=1e-12)


def test_no_truth_gives_none(config):
    run = synthetic_run(config)
    run.telemetry["truth_valid"] = 0
    rep = compute_report(run)
    assert rep["pose_error_rms"]["true"] is None and rep["truth_ticks"] == 0
    assert rep["pose_error_rms"]["encoder"] is not None


def test_sliding_share_inside_the_layer_and_after_the_transient(config):
    s_o = config.control.s_o_mps
    s = np.full((N, 6), 0.5 * s_o)
    t0 = N_APPROACH
    s[t0:t0 + 90, 0] = 2 * s_o         # leg 1: a reaching phase of 90 ticks (< 0.1 s)
    s[t0:t0 + 150, 1] = -2 * s_o       # leg 2: 150 ticks (> 0.1 s): the transient is longer
    s[t0 + 300:t0 + 345, 2] = 1.01 * s_o   # leg 3: 45 ticks out, well after the transient
    s[t0 + 400, 3] = s_o               # leg 4: on the edge counts as inside
    s[:t0, 4] = 5 * s_o                # leg 5: outside only during the approach
    s[t0:, 5] = 3 * s_o                # leg 6: never inside
    rep = compute_report(synthetic_run(config, s_mps=s))
    n = TRACK_TICKS
    assert rep["sliding_inside_boundary_fraction"] == pytest.approx(
        [1 - 90 / n, 1 - 150 / n, 1 - 45 / n, 1.0, 1.0, 0.0], abs=1e-12)
    after = round(TRANSIENT_S * 1000)          # ticks of the minimum transient
    assert rep["sliding_inside_boundary_fraction_after_transient"] == pytest.approx(
        [1.0, 1.0, 1 - 45 / (n - after), 1.0, 1.0, 0.0], abs=1e-12)
    assert rep["sliding_transient_end_s"][:2] == pytest.approx([TRANSIENT_S, 0.150], abs=1e-9)
    assert rep["sliding_transient_end_s"][5] is None
    assert rep["phases"]["approach"]["sliding_inside_boundary_fraction"][4] == 0.0


def test_forces_and_chattering(config):
    c = np.array([100.0, 200.0, 300.0, 400.0, 500.0, 600.0])
    u = c * np.where(np.arange(N) % 2 == 0, 1.0, -1.0)[:, None]     # switching every tick
    u[:N_APPROACH] = 0.0
    rep = compute_report(synthetic_run(config, u_n=u))
    assert rep["force_peak_n"] == pytest.approx(c, rel=1e-12)
    assert rep["force_rms_n"] == pytest.approx(c, rel=1e-12)
    assert rep["chattering_n"] == pytest.approx(4 * c, rel=1e-12)    # |1 + 2 + 1| c

    smooth = 300.0 * np.sin(2 * np.pi * 21.0 * np.arange(N) * 1e-3)[:, None] * np.ones(6)
    rep = compute_report(synthetic_run(config, u_n=smooth))
    # A 21 Hz sine of 300 N: RMS of the second difference 300 (2 pi 21e-3)^2 / sqrt 2.
    expected = 300.0 * (2 * np.pi * 21e-3) ** 2 / np.sqrt(2)
    assert rep["chattering_n"] == pytest.approx(np.full(6, expected), rel=2e-3)


def test_the_perturbation_is_zero_when_the_model_is_current(config):
    rep = compute_report(synthetic_run(config, age_ticks=0))
    delay = rep["delay_perturbation"]
    for key in ("m_row_pct", "v_of_total_force_pct", "g_pct"):
        assert delay[key]["count"] == TRACK_TICKS
        assert delay[key]["max"] == [0.0] * 6
    assert delay["model_age_ticks"]["max"] == 0.0


def test_the_perturbation_grows_with_the_age(config):
    p = [compute_report(synthetic_run(config, age_ticks=a))["delay_perturbation"]
         for a in (1, 3)]
    for key in ("m_row_pct", "v_of_total_force_pct", "g_pct"):
        one, three = np.array(p[0][key]["p50"]), np.array(p[1][key]["p50"])
        assert np.all(one > 0)
        # Smooth motion: the difference of a 3-tick-old model is about 3 times a 1-tick one.
        np.testing.assert_allclose(three / one, 3.0, rtol=0.05)
    assert p[1]["model_age_ticks"]["p50"] == 3.0


def test_a_step_is_reported_apart(config):
    run = synthetic_run(config, n=N_APPROACH + 2000)
    sp = run.telemetry["setpoint"]
    step = N_APPROACH + 300
    sp["l_d_m"][step:] += 0.01               # 10 mm in one tick: far above the rated speed
    fb = run.telemetry["feedback"]
    fb["e_m"] = fb["l_m"] - sp["l_d_m"]       # the legs stay on the path: e = -10 mm after
    rep = compute_report(run)
    settle = round(STEP_SETTLE_S * 1000)
    assert rep["tracking"]["steps_excluded"] == [[step, step + settle]]
    assert rep["phases"]["step"]["ticks"] == settle + 1
    assert rep["ticks"] == 2000 - (settle + 1)
    assert rep["phases"]["step"]["leg_error_max_m"] == pytest.approx([0.01] * 6, abs=1e-12)


def test_the_paper_window_is_reported_for_paper_runs(config):
    run = synthetic_run(config, n=N_APPROACH + 13_000, meta={"trajectory": "paper-smooth"})
    rep = compute_report(run)
    window = rep["phases"]["track_1_12s"]
    assert window["tick_range"] == [N_APPROACH + 1000, N_APPROACH + 12_000]
    run.meta["trajectory"] = "paper"          # eq. (10)'s window starts at 0.2 s
    rep = compute_report(run)
    assert rep["phases"]["track_1_12s"]["tick_range"] == [N_APPROACH + 800, N_APPROACH + 11_800]
    assert "track_1_12s" not in compute_report(synthetic_run(config))["phases"]


def test_timing_block(config):
    run = synthetic_run(config)
    st = run.telemetry["status"]
    st["lateness_ns"] = np.where(np.arange(N) < 990, 1000, 50_000)    # 1 % of ticks late
    st["exec_ns"] = 20_000
    st["overruns"] = np.arange(N) // 100
    run = type(run)(folder=run.folder, telemetry=np.delete(run.telemetry, [10, 11, 500]),
                    dynamics=run.dynamics, meta={**run.meta, "timing": {"pc": {"p50": 5}}},
                    config=run.config)
    timing = compute_report(run)["timing"]
    assert timing["ticks"] == N - 3 and timing["ticks_missing"] == 3
    # HdrHistogram keeps 3 significant digits: a value reads back within 0.1 %.
    assert timing["lateness_ns"]["p50"] == pytest.approx(1000, rel=1e-3)
    assert timing["lateness_ns"]["max"] == pytest.approx(50_000, rel=1e-3)
    assert timing["exec_ns"]["p99"] == pytest.approx(20_000, rel=1e-3)
    assert timing["overruns"] == (N - 1) // 100
    assert timing["model_age_ticks"]["p50"] == 2
    assert timing["meta"] == {"pc": {"p50": 5}}


def test_the_report_is_json(config):
    rep = compute_report(synthetic_run(config))
    text = json.dumps(rep, allow_nan=False)
    assert json.loads(text) == rep
    for key in ("pose_error_rms", "pose_error_max", "leg_error_rms_m",
                "sliding_inside_boundary_fraction", "force_peak_n", "force_rms_n",
                "chattering_n", "delay_perturbation", "timing"):
        assert key in rep
