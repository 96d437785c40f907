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
    # 0: from the machine's actuator (its acceleration_max_mps2, reached in 20 ms): a
    # controlled stop within what the drives were planned for.
    stop_decel_mps2: float = param(0.0, "m/s^2", "HOLD and STOPPING decelerate each leg from "
                                   "its setpoint velocity at most this much (0: "
                                   "actuator.acceleration_max_mps2)", ge=0, le=1e4)
    stop_jerk_mps3: float = param(0.0, "m/s^3", "... with the deceleration changing at most "
                                  "this fast (0: the deceleration reached in 20 ms)", ge=0,
                                  le=1e7)
    # LinuxCNC's FERROR and MIN_FERROR: the limit is min_ferror_m at rest and grows linearly
    # with the setpoint speed to ferror_m at the actuator's speed_max_mps.
    ferror_m: float = param(0.01, "m", "following error limit of a leg at the actuator's "
                            "full speed (|l - l_d| beyond it: FOLLOWING_ERROR)", gt=0, le=1.0)
    min_ferror_m: float = param(0.002, "m", "... at rest (linear in |l_dot_d| between)",
                                gt=0, le=1.0)
    dac_tolerance_v: float = param(0.05, "V", "the DAC readback further than this from the "
                                   "volts last written: DAC_READBACK (one LSB of the 12-bit "
                                   "+-10 V DAC is 4.9 mV)", gt=0, le=20)
    frozen_ticks: int = param(10, "ticks", "a counter that reads the same for this many "
                              "ticks while its setpoint moves faster than frozen_speed_mps: "
                              "ENCODER_FROZEN", ge=2, le=1_000_000)
    frozen_speed_mps: float = param(0.005, "m/s", "... (2.4 counts a tick at 1 kHz: a moving "
                                    "counter changes every tick)", gt=0, le=100)
    no_motion_ticks: int = param(20, "ticks", "the force at the peak for this many ticks "
                                 "while the leg's error grows: FORCE_NO_MOTION", ge=1,
                                 le=1_000_000)
    orphan_timeout_s: float = param(5.0, "s", "spm dsp stops itself when its PC has been "
                                    "gone, or its launcher gone with no PC, this long", gt=0,
                                    le=8.0)

    def _check(self) -> list[Problem]:
        problems = []
        if self.model_max_age_s <= self.model_stale_s:
            problems.append(Problem("model_max_age_s", f"{self.model_max_age_s:g} s",
                                    f"more than model_stale_s = {self.model_stale_s:g} s"))
        if self.ferror_m < self.min_ferror_m:
            problems.append(Problem("ferror_m", f"{self.ferror_m:g} m",
                                    f"at least min_ferror_m = {self.min_ferror_m:g} m"))
        return problems

