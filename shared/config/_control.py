"""Settings of the DSP's servo law (``[control]``) and of its supervisor (``[supervisor]``).

The law is eq. (9) of the paper with its gains; the velocity estimator is a second-order
tracking observer on the measured position (docs/servo.md). The supervisor's limits are in
seconds and metres here; the servo turns them into ticks of ``[dsp] period_ns`` once.
"""

from __future__ import annotations

from dataclasses import dataclass

from shared.config._schema import param
from shared.errors import Problem


@dataclass(frozen=True, eq=False)
class ControlConfig:
    """Eq. (9): u = m_jj [l_dd_d - lambda e_dot - k sat(s, s_o)] + n + V + G, every leg alike."""

    lambda_rad_s: float = param(60.0, "rad/s", "lambda: the sliding surface's bandwidth, "
                                "s = e_dot + lambda e", gt=0, le=10_000)
    s_o_mps: float = param(0.05, "m/s", "s_o: boundary layer thickness of sat(s, s_o)",
                           gt=0, le=100)
    k_n_per_kg: float = param(1.5, "N/kg", "k: switching gain (times m_jj: newtons)", ge=0,
                              le=10_000)
    estimator_bandwidth_hz: float = param(
        80.0, "Hz", "natural frequency of the leg-rate tracking observer (critically damped); "
        "the servo uses at most a fifth of its rate 1/dsp.period_ns", gt=0, le=100_000)


@dataclass(frozen=True, eq=False)
class SupervisorConfig:
    """Limits that move the supervisor between its states (shared.servo_states)."""

    stroke_margin_m: float = param(0.005, "m", "soft stroke limits: this far inside "
                                   "geometry.leg_length_min_m / leg_length_max_m", ge=0,
                                   le=1.0)
    saturation_time_s: float = param(0.1, "s", "the law asking beyond the peak force for "
                                     "this long in a row: SATURATION, controlled stop", gt=0,
                                     le=60)
    model_stale_s: float = param(0.01, "s", "a dynamics model older than this is flagged "
                                 "MODEL_STALE (and kept)", gt=0, le=60)
    model_max_age_s: float = param(0.1, "s", "... older than this: MODEL_TOO_OLD, HOLD",
                                   gt=0, le=600)
    pc_lost_stop_s: float = param(0.5, "s", "PC heartbeat lost: HOLD, and after this long "
                                  "in HOLD a controlled stop", ge=0, le=600)
    rest_speed_mps: float = param(0.002, "m/s", "a controlled stop is at rest once every "
                                  "estimated leg rate stays below this", gt=0, le=10)
    rest_time_s: float = param(0.05, "s", "... for this long; then the amplifiers go off",
                               ge=0, le=60)
    stop_timeout_s: float = param(2.0, "s", "a controlled stop that is not at rest by then "
                                  "switches the amplifiers off anyway (brakes hold)", gt=0,
                                  le=600)
    # 10 ms: gaps of 1-8 ms are routine on the shared VMs (hundreds a minute), longer ones
    # rare; a warning on every routine gap would say nothing. Only while the amplifiers are
    # on (in IDLE missed deadlines are only counted).
    overrun_allowance: int = param(10, "ticks", "with the amplifiers on, a wake-up that "
                                   "missed more deadlines than this latches OVERRUN (a "
                                   "warning; the board's watchdog acts on longer gaps)",
                                   ge=0, le=1_000_000)
    orphan_timeout_s: float = param(5.0, "s", "spm dsp stops itself when its PC has been "
                                    "gone, or its launcher gone with no PC, this long", gt=0,
                                    le=8.0)
    start_tolerance_m: float = param(0.002, "m", "RUN is refused (REFUSED, START_DISTANCE) "
                                     "when its first setpoint is farther than this from a "
                                     "leg's measured length", gt=0, le=1.0)

    def _check(self) -> list[Problem]:
        if self.model_max_age_s <= self.model_stale_s:
            return [Problem("model_max_age_s", f"{self.model_max_age_s:g} s",
                            f"more than model_stale_s = {self.model_stale_s:g} s")]
        return []

