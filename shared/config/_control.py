"""Settings of the DSP's servo law (``[control]``) and of its supervisor (``[supervisor]``).

The law is eq. (9) of the paper with its gains; the velocity estimator is a second-order
tracking observer on the measured position (docs/servo.md). The supervisor's limits are in
seconds and metres here; the servo turns them into ticks of ``[dsp] period_ns`` once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from shared.config._schema import param
from shared.errors import Problem

# The servo runs the observer at most this fraction of its rate (a faster one would only pass
# the counts' quantisation through).
OBSERVER_RATE_SHARE = 0.2
# A loop whose error modes grow by less than this a period is at the edge (the law with
# k = 0 has no position feedback: its error's integrator sits at exactly 1).
RADIUS_TOLERANCE = 1e-9
# The stable-range search looks no lower than this (rad/s, 1/s): a gain below it is no loop.
STABLE_SCAN_FLOOR = 1e-3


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


def observer_bandwidth_hz(control: ControlConfig, period_ns: int) -> float:
    """The leg-rate observer's natural frequency the servo uses, Hz: the configured one, at
    most OBSERVER_RATE_SHARE of the servo rate 1/period."""
    return min(control.estimator_bandwidth_hz, OBSERVER_RATE_SHARE * 1e9 / period_ns)


def observer_gains(omega_rad_s: float, dt_s: float) -> tuple[float, float]:
    """(alpha, beta) of the critically damped tracking observer (dsp_node._estimator):
    both error poles at p = exp(-omega dt); alpha = 1 - p^2, beta = (1 - p)^2."""
    p = math.exp(-omega_rad_s * dt_s)
    return 1.0 - p * p, (1.0 - p) ** 2


def loop_radius(lambda_rad_s: float, k_over_so: float, period_s: float,
                omega_rad_s: float) -> float:
    """The spectral radius of one leg's discrete error loop inside the boundary layer: a mass
    the model cancels, the force held over each period (zero-order hold), the rate from the
    observer fed the planned acceleration (it sees the law's own correction one period
    late), eq. (9)'s correction a = -lambda e_dot - (k/s_o) (e_dot + lambda e) on the
    observer's e_dot and the measured e. State after the tick's observer update: [e, e_dot,
    the observer's e and e_dot]. Below 1: stable."""
    t, c = period_s, k_over_so
    alpha, beta = observer_gains(omega_rad_s, t)
    with np.errstate(all="ignore"):     # gains so high that a term overflows: not stable
        a = np.array([-c * lambda_rad_s, 0.0, 0.0, -(lambda_rad_s + c)])   # the correction
        e_next = np.array([1.0, t, 0.0, 0.0]) + 0.5 * t * t * a
        rate_next = np.array([0.0, 1.0, 0.0, 0.0]) + t * a
        predicted = np.array([0.0, 0.0, 1.0, t])
        residual = e_next - predicted
        step = np.array([e_next, rate_next, predicted + alpha * residual,
                         np.array([0.0, 0.0, 0.0, 1.0]) + beta / t * residual])
        if not np.isfinite(step).all():
            return math.inf
        return float(np.abs(np.linalg.eigvals(step)).max())


def _largest_stable(radius, hi: float) -> float:
    """The largest x in (0, hi] with radius(x) stable (0.0: none), by a scan on a log grid
    from hi down to STABLE_SCAN_FLOOR, then bisection at the first stable point's edge."""
    grid = np.geomspace(hi, min(hi, STABLE_SCAN_FLOOR), 400)
    stable = [x for x in grid if radius(x) <= 1.0 + RADIUS_TOLERANCE]
    if not stable:
        return 0.0
    lo = stable[0]
    up = grid[max(0, int(np.flatnonzero(grid == lo)[0]) - 1)]
    for _ in range(40):
        mid = math.sqrt(lo * up)
        lo, up = (mid, up) if radius(mid) <= 1.0 + RADIUS_TOLERANCE else (lo, mid)
    return lo


def gain_problems(control: ControlConfig, period_ns: int) -> list[Problem]:
    """The law's gains against the discrete loop's stable range at the servo period (a
    loop_radius above 1: the error grows every period until the force saturates). The
    bound is stated for lambda with the other gains, or for k/s_o when no lambda is stable."""
    t = period_ns * 1e-9
    omega = 2 * math.pi * observer_bandwidth_hz(control, period_ns)
    lam, c = control.lambda_rad_s, control.k_n_per_kg / control.s_o_mps
    rho = loop_radius(lam, c, t, omega)
    if rho <= 1.0 + RADIUS_TOLERANCE:
        return []
    found = (f"lambda {lam:g} rad/s, k/s_o {c:g} 1/s at dsp.period_ns = {period_ns} with "
             f"the observer at {omega / (2 * math.pi):g} Hz: the discrete loop grows "
             f"{rho:.4g}x a period")
    best_lam = _largest_stable(lambda x: loop_radius(x, c, t, omega), 1e3 * max(lam, 1 / t))
    if best_lam > 0:
        return [Problem("control.lambda_rad_s", found,
                        f"a stable loop: lambda_rad_s <= {best_lam:.4g} rad/s with these "
                        f"(lambda T <= {best_lam * t:.3g})")]
    best_c = _largest_stable(lambda x: loop_radius(lam, x, t, omega), 1e3 * c)
    bound = (f"k_n_per_kg / s_o_mps <= {best_c:.4g} 1/s with this lambda" if best_c > 0
             else "lower lambda_rad_s and k_n_per_kg / s_o_mps")
    return [Problem("control.k_n_per_kg, control.s_o_mps", found, f"a stable loop: {bound}")]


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
    model_max_age_s: float = param(0.25, "s", "... older than this: MODEL_TOO_OLD, HOLD",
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
    # The jerk bounds the feed-forward's change a tick only through the mass matrix, which the
    # coupled legs of some directions raise past 100 kg (1000 m/s^3: 100 N a tick and more).
    stop_force_step_n: float = param(80.0, "N", "... and the ramp's own force change a tick "
                                     "(the model's M times the change of acceleration) at "
                                     "most this on every leg: the ramp lengthens for it (0: "
                                     "no bound but the jerk)", ge=0, le=1e6)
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
    start_tolerance_m: float = param(0.002, "m", "RUN is refused (REFUSED, START_DISTANCE) "
                                     "when its first setpoint is farther than this from a "
                                     "leg's measured length", gt=0, le=1.0)
    start_speed_mps: float = param(0.005, "m/s", "RUN is refused (REFUSED, START_SPEED) "
                                   "when its first setpoint asks a leg to move faster than "
                                   "this: a run starts from rest (a PC that posts RUN late "
                                   "would start the DSP in the middle of its move)", gt=0,
                                   le=10.0)

    def _check(self) -> list[Problem]:
        problems = []
        if self.model_max_age_s <= self.model_stale_s:
            problems.append(Problem("model_max_age_s", f"{self.model_max_age_s:g} s",
                                    f"more than model_stale_s = {self.model_stale_s:g} s"))
        if self.ferror_m < self.min_ferror_m:
            problems.append(Problem("ferror_m", f"{self.ferror_m:g} m",
                                    f"at least min_ferror_m = {self.min_ferror_m:g} m"))
        return problems

