"""The servo tick's arithmetic as compiled kernels: numpy's per-call overhead (about 0.5 us a
ufunc on these machines, 40 of them a tick) is most of a tick in plain numpy, and numba takes
it to about a microsecond a call. Arrays (6,) and (6, 6) float64, the caller's, written in
place; nothing allocates. The formulas are documented where they are used (_estimator,
_law); each loop here is over the six legs.

``servo_tick`` is the whole of ServoCore's tick but the supervisor's decisions in one call
(eager signature): the model, the hold target and the setpoint tracked, the observer, eq.
(9) and the limit, the supervision inputs and every telemetry field of the tick, written
through int64 views of the records (``shared.records.record_words``), and whether the
supervisor has anything to act on (``quiet_tick``). In the paced loop each Python-level
operation costs 3-10x its hot figure, so one call with 22 arguments beats a dozen field
writes and three kernel calls. ``servo_prepare`` / ``servo_finish`` are its two halves, for
a ServoCore given another estimator or law (they run in between, in Python).
"""

from __future__ import annotations

import numpy as np
from numba import njit, types

from shared import numba_cache
from shared.dpram._kernels import (
    G_CAPACITY,
    G_HEAD,
    G_N,
    POP_CORRUPT,
    POP_OK,
    S_N,
    S_TAIL,
    fifo_pop,
)
from shared.records import (
    BOARD_COMMAND,
    BOARD_FEEDBACK,
    DYNAMICS,
    SETPOINT,
    TELEMETRY,
    field_offset,
    field_word,
    record_words,
)
from shared.servo_states import Fault

numba_cache.install()  # before the first @njit (see shared.numba_cache)


# Inlined into servo_tick (which passes has_acc as the literal True: its own compile of
# the kernel otherwise, beside the Python callers' for a bool).
@njit(cache=True, nogil=True, inline="always")
def observer_update(x, v, length, acc, has_acc, dt, alpha, beta):   # pragma: no cover
    """Predict with the acceleration fed forward (if ``has_acc``), correct with the residual."""
    for j in range(6):
        a = acc[j] if has_acc else 0.0
        xp = x[j] + v[j] * dt + 0.5 * a * dt * dt
        vp = v[j] + a * dt
        r = length[j] - xp
        x[j] = xp + alpha * r
        v[j] = vp + beta / dt * r


@njit(cache=True, nogil=True)
def sliding_mode(l, l_dot, l_d, l_dot_d, l_dd_d, m, vv, g, lam, inv_so, k, limit,
                 e, e_dot, s, n, u_request, u):                        # pragma: no cover
    """Eq. (9) with n_j over k != j; returns True if a force was limited."""
    limited = False
    for j in range(6):
        ej = l[j] - l_d[j]
        edj = l_dot[j] - l_dot_d[j]
        sj = edj + lam * ej
        sat = sj * inv_so
        if sat > 1.0:
            sat = 1.0
        elif sat < -1.0:
            sat = -1.0
        nj = 0.0
        for c in range(6):
            if c != j:
                nj += m[j, c] * l_dd_d[c]
        uj = m[j, j] * (l_dd_d[j] - lam * edj - k * sat) + nj + vv[j] + g[j]
        e[j], e_dot[j], s[j], n[j], u_request[j] = ej, edj, sj, nj, uj
        if uj > limit:
            u[j] = limit
            limited = True
        elif uj < -limit:
            u[j] = -limit
            limited = True
        else:
            u[j] = uj            # NaN stays NaN (compares False): the board sends 0
    return limited


@njit(cache=True, nogil=True)
def outside_or_rate(l, l_dot, l_d, check_target, lo, hi, clip_out):    # pragma: no cover
    """(any leg or target outside [lo, hi], max |l_dot|); ``clip_out`` gets l clipped."""
    outside = False
    rate = 0.0
    for j in range(6):
        lj = l[j]
        if not (lo <= lj <= hi):
            outside = True
        if check_target and not (lo <= l_d[j] <= hi):
            outside = True
        clip_out[j] = min(max(lj, lo), hi)
        r = abs(l_dot[j])
        if r > rate or r != r:
            rate = r
    return outside, rate


# ---- the controlled stop: a jerk-limited ramp to rest -------------------------------------
# The stop is planned once, at its first tick, for all six legs together: three phases of
# whole ticks common to every leg (the deceleration rising at a constant jerk, held, falling
# to 0), each leg's peak deceleration solved so that its rate reaches 0 exactly at the end.
# Common phases, not each leg its own: the law's force couples the legs through M (eq. 9's
# n_j), and a tick where some legs' jerk reverses while the others' does not adds their
# couplings instead of cancelling them (real time, a HOLD at 0.07-0.1 m/s: 89-130 N a tick at
# the legs' staggered switches, against 50-60 N along the ramp; issue 17).
# The plan (int64 (3,)): the ticks of the rising (and of the falling) phase, of the held
# one, and the ticks done so far.
R_N, R_HELD, R_DONE, R_N_PLAN = range(4)
# The plans ramp_start looks at, at most, on the stop's first tick (2 us for this machine's
# model; 126 us when all 200 are looked at, 387 us for 1000: a tick's third; load 5): enough
# for a bound of 80 N on legs of 10 t m/s^2; none within the bound among them: the jerk's
# shortest plan is taken.
RAMP_SEARCH = 200


@njit(cache=True, nogil=True, inline="always")
def ramp_peaks(v, a, n, held, dt, peak_out):                        # pragma: no cover
    """Each leg's peak acceleration p_j (into ``peak_out``) of the plan (``n``, ``held``):
    the rate v_j reaches 0 at its end, p_j = -(v_j / dt + n a_j / 2) / (n + held)."""
    for j in range(6):
        peak_out[j] = -(v[j] / dt + 0.5 * n * a[j]) / (n + held)


@njit(cache=True, nogil=True, inline="always")
def ramp_force_step(m, a, peak, n):                                 # pragma: no cover
    """The largest force change a tick (N) the plan's rising and falling phases ask through
    the model's ``m`` (6, 6): max over the legs of |m (peak - a) / n| and |m peak / n|."""
    worst = 0.0
    for j in range(6):
        rise = fall = 0.0
        for c in range(6):
            rise += m[j, c] * (peak[c] - a[c])
            fall += m[j, c] * peak[c]
        worst = max(worst, abs(rise) / n, abs(fall) / n)
    return worst


@njit(cache=True, nogil=True)
def ramp_start(v, a, decel, jerk, m, force_step, dt, peak_out, plan_out):  # pragma: no cover
    """Plan the stop from the leg rates ``v`` (6,) m/s and accelerations ``a`` (6,) m/s^2
    within the deceleration ``decel`` (m/s^2) and the jerk ``jerk`` (m/s^3), in steps of
    ``dt`` s: the shortest plan (n rising ticks, h held, n falling) in which every leg's
    acceleration moves linearly from a_j to its peak p_j in n ticks (|p_j - a_j| <= jerk n
    dt), holds it h ticks and falls to 0 in n (|p_j| <= min(decel, jerk n dt)), its rate
    reaching 0 exactly (``ramp_peaks``); and, ``force_step`` > 0, in which the change of the
    feed-forward force a tick through the model's mass matrix ``m`` (6, 6) is at most
    ``force_step`` N on every leg (``ramp_force_step``: the jerk alone bounds it only through
    the mass, which the coupled legs of some directions raise to 100 kg and more). From a = 0
    every p_j is proportional to v_j: the platform stops along its path. ``peak_out`` (6,)
    gets p, ``plan_out`` (R_N_PLAN,) the plan (``ramp_step`` reads both)."""
    jd = jerk * dt
    a_max = v_max = 0.0
    for j in range(6):
        a_max = max(a_max, abs(a[j]))
        v_max = max(v_max, abs(v[j]))
    plan_out[R_N] = plan_out[R_HELD] = plan_out[R_DONE] = 0
    if a_max == 0.0 and v_max == 0.0:     # at rest already: nothing to plan
        for j in range(6):
            peak_out[j] = 0.0
        return
    n_lo = max(1, int(np.ceil(a_max / jd - 1e-9)))
    n_hi = n_lo + int(np.ceil(decel / jd)) + 2      # the jerk's plans
    if force_step > 0.0:
        # A force bound may need longer: the rising phase's step tends to |m a| / n.
        m_norm = 0.0
        for j in range(6):
            row = 0.0
            for c in range(6):
                row += abs(m[j, c])
            m_norm = max(m_norm, row)
        n_hi += int(min(RAMP_SEARCH, np.ceil(2.0 * m_norm * (a_max + jd) / force_step)))
    n_hi = min(n_hi, n_lo + RAMP_SEARCH)
    best_n, best_h, best_t, bounded = 0, 0, -1, False
    for n in range(n_lo, n_hi):
        if bounded and 2 * n >= best_t:
            break                       # no shorter plan left to find
        p_lim = min(decel, jd * n)
        m_min = 0.0                     # the least n + h that keeps every leg in its limits
        for j in range(6):
            c = -(v[j] / dt + 0.5 * n * a[j])
            m_min = max(m_min, abs(c) / p_lim)
            room = a[j] + jd * n if c > 0.0 else jd * n - a[j]   # to the jerk's edge
            if c != 0.0:
                m_min = max(m_min, abs(c) / room if room > 0.0 else np.inf)
        if m_min == np.inf:
            continue
        h = h_jerk = max(0, int(np.ceil(m_min * (1.0 - 1e-12) - n)))
        ok = True
        if force_step > 0.0:
            # The falling phase's step shrinks as 1 / (n + h): hold longer for it; the
            # rising one's does not (it tends to -a / n): a longer n, the next candidate.
            ramp_peaks(v, a, n, h, dt, peak_out)
            f = ramp_force_step(m, a, peak_out, n)
            if f > force_step:
                h = max(h, int(np.ceil((n + h) * f / force_step * (1.0 - 1e-12))) - n)
                ramp_peaks(v, a, n, h, dt, peak_out)
                ok = ramp_force_step(m, a, peak_out, n) <= force_step * (1.0 + 1e-9)
        if ok and (not bounded or 2 * n + h < best_t):
            best_n, best_h, best_t, bounded = n, h, 2 * n + h, True
        elif not bounded and (best_t < 0 or 2 * n + h_jerk < best_t):
            best_n, best_h, best_t = n, h_jerk, 2 * n + h_jerk   # within the jerk at least
    ramp_peaks(v, a, best_n, best_h, dt, peak_out)
    plan_out[R_N], plan_out[R_HELD] = best_n, best_h


@njit(cache=True, nogil=True)
def ramp_step(p, v, a, peak, plan, dt):                               # pragma: no cover
    """One step ``dt`` s of the stop ``ramp_start`` planned (``peak``, ``plan``): positions
    ``p``, rates ``v`` and accelerations ``a`` (6,) advanced in place, every leg in the same
    phase: a linear to its peak, held, linear to 0, the rate 0 at the last step. The
    acceleration is linear within a step: rate and position integrate it exactly. Returns
    True while the stop goes on (False: every v and a are 0, or no stop is planned)."""
    n, held, k = plan[R_N], plan[R_HELD], plan[R_DONE]
    total = 2 * n + held
    if k >= total:
        return False
    last = k + 1 == total
    for j in range(6):
        if k < n:                          # rising: the rest of the way in n - k steps
            x = a[j] + (peak[j] - a[j]) / (n - k)
        elif k < n + held:
            x = peak[j]
        else:                              # falling: to 0 in total - k steps
            x = a[j] * (total - k - 1) / (total - k)
        p[j] += v[j] * dt + (2.0 * a[j] + x) * dt * dt / 6.0
        v[j] = 0.0 if last else v[j] + 0.5 * (a[j] + x) * dt
        a[j] = 0.0 if last else x
    plan[R_DONE] = k + 1
    return not last


# ---- the whole tick in one call ---------------------------------------------------------
# The records are passed as int64 views of their bytes (shared.records.record_words) and
# read and written at fixed word offsets (below; shared.records is in KERNEL_SOURCES: a
# layout change recompiles). One call instead of a dozen field writes and three kernel
# calls: in the paced loop every Python-level operation costs 3-10x its hot figure.

_TEL, _FB, _SP, _DYN = TELEMETRY, BOARD_FEEDBACK, SETPOINT, DYNAMICS
T_TICK, T_T = field_word(_TEL, "feedback", "tick"), field_word(_TEL, "feedback", "t_ns")
T_L, T_LD = field_word(_TEL, "feedback", "l_m"), field_word(_TEL, "feedback", "l_dot_mps")
T_U, T_S, T_E = (field_word(_TEL, "feedback", f) for f in ("u_n", "s_mps", "e_m"))
T_FAULTS = field_word(_TEL, "feedback", "faults")
T_LATE, T_OVER, T_BSTAT, T_MTICK, T_MAGE, T_SPTICK = (
    field_word(_TEL, "status", f) for f in ("lateness_ns", "overruns", "board_status",
                                            "model_tick", "model_age_ticks", "setpoint_tick"))
T_SP = field_word(_TEL, "setpoint")
T_SPL, T_SPLD, T_SPLDD = (T_SP + field_word(_SP, f)
                          for f in ("l_d_m", "l_dot_d_mps", "l_dd_d_mps2"))
T_UREQ = field_word(_TEL, "u_request_n")
T_STATE4 = field_offset(_TEL, "feedback", "state") // 4   # int32 fields: via an int32 view
T_FIFO4 = field_offset(_TEL, "status", "fifo_level") // 4
SP_WORDS, SP_TICK = _SP.itemsize // 8, field_word(_SP, "tick")
FB_L, FB_STATUS = field_word(_FB, "leg_length_m"), field_word(_FB, "status")
FB_DAC = field_word(_FB, "dac_v")
D_TICK, D_M, D_V, D_G = (field_word(_DYN, f) for f in ("tick", "m_kg", "v_n", "g_n"))
D_VALID = field_offset(_DYN, "valid")                        # a byte
C_FORCE = field_word(BOARD_COMMAND, "force_n")
C_ENABLE = field_offset(BOARD_COMMAND, "enable")             # a byte
BOARD_FAULT_BITS = int(Fault.board())
# Hold modes of the target (ServoCore): follow the legs (amplifiers off), hold where they
# stand inside the soft limits (just armed), keep it.
FOLLOW, RETARGET, KEEP = 0, 1, 2
# Parameter vector ``par`` (float64): the law's gains and limit, the soft stroke limits, the
# supervisor's quiet-tick thresholds, the stop ramp's limits (deceleration, jerk, force
# change a tick), the motion supervision's
# (following error at rest and at full speed, the full speed, volts per newton, the DAC's
# tolerance, the frozen counter's speed and ticks, the no-motion ticks).
(P_LAM, P_INV_SO, P_K, P_LIMIT, P_LO, P_HI, P_STALE, P_MAX_AGE, P_ALLOW, P_PERIOD, P_DECEL,
 P_JERK, P_FSTEP, P_FERR, P_MIN_FERR, P_VMAX, P_V_PER_N, P_DAC_TOL, P_FROZEN_V, P_FROZEN_N,
 P_NOMO_N, P_N) = range(22)
# Rows of the tick's block (ServoCore): M (6 rows), V, G, the target (the hold position, the
# ramp's), the legs clipped inside the soft limits, a scratch row (the largest rate), the
# ramp's rate, acceleration and planned peak acceleration; the motion supervision's: the
# last tick's leg lengths and |e|, the ticks a counter has stood still while its setpoint
# moved, the ticks the force has been at the limit while |e| grew.
(B_V, B_G, B_HOLD, B_CLIP, B_SCRATCH, B_RV, B_RA, B_RPEAK, B_PREV_L, B_PREV_E, B_FROZEN,
 B_NOMO, B_ROWS) = range(6, 19)
# The tick's integers ``ints``: the model's tick; 1 when the last tick tracked a setpoint
# (the next that does not starts a ramp from it); 1 while the ramp moves; the ramp's plan
# (R_N_PLAN words from I_PLAN: ramp_start's).
I_MTICK, I_TRACKED, I_RAMPING, I_PLAN = range(4)
I_N = I_PLAN + R_N_PLAN
# The tick's answer: bits of what the supervisor has to look at; the motion supervision's
# findings (MOTION: any of them).
OUTSIDE, LIMITED, QUIET, FERROR, DAC_BAD, FROZEN, NO_MOTION = 1, 2, 4, 8, 16, 32, 64
MOTION = FERROR | DAC_BAD | FROZEN | NO_MOTION

# Eager signatures: a call with other types is converted or refused (a TypeError, which the
# servo latches as INTERNAL), never compiled on the 1 ms path.
_W, _F, _F2, _B, _I = (types.int64[::1], types.float64[::1], types.float64[:, ::1],
                       types.boolean, types.int64)
_PREPARE = (_W, _W, _W, _B, _W, _B, _F2, _W, _I, _F)
# active, running, pc_alive, has_sp, tick, t_ns, late, the board command's words
_TAIL = (_B, _B, _B, _B, _I, _I, _I, _W)
SIG_TICK = _I(*_PREPARE, _F2, types.float64, types.float64, types.float64, _F2, *_TAIL)
SIG_PREPARE = types.none(*_PREPARE)
# The law's rows as C arrays, as servo_tick hands them to _finish: one compile of _finish
# (and of supervise_motion, outside_or_rate) serves both (any layout compiled them twice).
SIG_FINISH = _I(_W, _W, _W, _B, _F2, _W, _F, _F, _F, _F, _F, _F, _B, *_TAIL)


@njit(cache=True, nogil=True)
def quiet_tick(running, board_status, pc_alive, has_sp, model_age, outside, limited,
               lateness_ns, par, motion):                           # pragma: no cover
    """True when Supervisor.check would only clear its counters: RUNNING with a setpoint,
    the PC alive, no board fault, nothing outside the stroke or limited, no finding of the
    motion supervision (``motion``: its bits), the model fresh, no overrun beyond the
    allowance (test_fused_tick checks it against ``check``)."""
    return (running and pc_alive and has_sp and not outside and not limited and motion == 0
            and board_status & BOARD_FAULT_BITS == 0 and model_age <= par[P_STALE]
            and model_age <= par[P_MAX_AGE]
            and lateness_ns // np.int64(par[P_PERIOD]) <= par[P_ALLOW])


@njit(cache=True, nogil=True)
def _prepare(tel, fb, sp, tracking, dyn, has_dyn, block, ints, mode, par):  # pragma: no cover
    """The model (a new valid DYNAMICS), the hold target and the setpoint tracked."""
    tf, ff = tel.view(np.float64), fb.view(np.float64)
    if has_dyn and dyn.view(np.uint8)[D_VALID]:
        df = dyn.view(np.float64)
        for i in range(36):
            block[i // 6, i % 6] = df[D_M + i]
        for j in range(6):
            block[B_V, j] = df[D_V + j]
            block[B_G, j] = df[D_G + j]
        ints[I_MTICK] = dyn[D_TICK]
    hold, rv, ra = block[B_HOLD], block[B_RV], block[B_RA]
    lo, hi = par[P_LO], par[P_HI]
    plan = ints[I_PLAN:I_PLAN + R_N_PLAN]
    if mode != KEEP:
        ints[I_TRACKED] = 0
        plan[R_N] = plan[R_HELD] = plan[R_DONE] = 0
        for j in range(6):
            lj = ff[FB_L + j]
            hold[j] = lj if mode == FOLLOW else min(max(lj, lo), hi)
            rv[j] = 0.0
            ra[j] = 0.0
    if tracking:
        for i in range(SP_WORDS):
            tel[T_SP + i] = sp[i]
        for j in range(6):           # where a stop would start from
            hold[j] = tf[T_SPL + j]
            rv[j] = tf[T_SPLD + j]
            ra[j] = tf[T_SPLDD + j]
        ints[I_TRACKED] = 1
        ints[I_RAMPING] = 0
    else:
        # Not tracking with the amplifiers on: the last target decelerates to rest along the
        # jerk-limited ramp (started on the first such tick), then holds.
        dt = par[P_PERIOD] * 1e-9
        if ints[I_TRACKED]:
            ints[I_TRACKED] = 0
            ramp_start(rv, ra, par[P_DECEL], par[P_JERK], block[0:6], par[P_FSTEP], dt,
                       block[B_RPEAK], plan)
        ints[I_RAMPING] = ramp_step(hold, rv, ra, block[B_RPEAK], plan, dt)
        tel[T_SP + SP_TICK] = -1
        for j in range(6):
            tf[T_SPL + j] = hold[j]
            tf[T_SPLD + j] = rv[j]
            tf[T_SPLDD + j] = ra[j]


@njit(cache=True, nogil=True)
def supervise_motion(ff, tf, cf, was_on, block, e, u_req, active, par):  # pragma: no cover
    """The motion supervision of one tick (LinuxCNC's following error, a drive's readback
    checks), with the amplifiers on (``active``; off: the counters cleared). ``ff``, ``tf``,
    ``cf``: the board feedback's, the telemetry's and the board command's float words (the
    command still the last tick's: what was written); ``was_on``: its enable. Per leg:

    - FERROR: |e| beyond the limit min_ferror + (ferror - min_ferror) |l_dot_d| / v_max
      (at most ferror), or not finite;
    - DAC_BAD: the DAC readback (the last write, 12-bit) further than the tolerance from the
      volts of the force last written (a non-finite force is sent as 0 V), when it was on;
    - FROZEN: the leg length (its counter) the same for P_FROZEN_N ticks in a row while its
      setpoint moves faster than P_FROZEN_V;
    - NO_MOTION: the force asked beyond the limit while |e| grew, P_NOMO_N ticks in a row.

    Returns the bits found."""
    motion = 0
    prev_l, prev_e, frozen, nomo = (block[B_PREV_L], block[B_PREV_E], block[B_FROZEN],
                                    block[B_NOMO])
    span = par[P_FERR] - par[P_MIN_FERR]
    for j in range(6):
        lj, ej = ff[FB_L + j], e[j]
        if active:
            speed = abs(tf[T_SPLD + j])
            limit = par[P_FERR] if speed >= par[P_VMAX] else par[P_MIN_FERR] + span * (
                speed / par[P_VMAX])
            if not abs(ej) <= limit:
                motion |= FERROR
            if was_on:
                uj = cf[C_FORCE + j]
                want = uj * par[P_V_PER_N] if uj == uj else 0.0
                if not abs(ff[FB_DAC + j] - want) <= par[P_DAC_TOL]:
                    motion |= DAC_BAD
            if lj == prev_l[j] and speed > par[P_FROZEN_V]:
                frozen[j] += 1.0
                if frozen[j] >= par[P_FROZEN_N]:
                    motion |= FROZEN
            else:
                frozen[j] = 0.0
            if abs(u_req[j]) > par[P_LIMIT] and abs(ej) > prev_e[j]:
                nomo[j] += 1.0
                if nomo[j] >= par[P_NOMO_N]:
                    motion |= NO_MOTION
            else:
                nomo[j] = 0.0
        else:
            frozen[j] = nomo[j] = 0.0
        prev_l[j], prev_e[j] = lj, abs(ej)
    return motion


@njit(cache=True, nogil=True)
def _finish(tel, fb, sp, tracking, block, ints, par, l_dot, u, s, e, u_req, limited, active,
            running, pc_alive, has_sp, tick, t_ns, lateness_ns, cmd):  # pragma: no cover
    """The supervision inputs; the force and the enable into the telemetry and the board
    command ``cmd`` (BOARD_COMMAND words; ``active``: the state before the supervisor's
    check, the caller corrects both when the check changes that); the tick's other
    telemetry fields."""
    tf, ff, cf = tel.view(np.float64), fb.view(np.float64), cmd.view(np.float64)
    l = ff[FB_L:FB_L + 6]
    outside, rate = outside_or_rate(l, l_dot, tf[T_SPL:T_SPL + 6], tracking, par[P_LO],
                                    par[P_HI], block[B_CLIP])
    block[B_SCRATCH, 0] = rate
    model_age = tick - ints[I_MTICK]
    motion = supervise_motion(ff, tf, cf, cmd.view(np.uint8)[C_ENABLE] != 0, block, e, u_req,
                              active, par)
    for j in range(6):
        tf[T_L + j] = l[j]
        tf[T_LD + j] = l_dot[j]
        tf[T_U + j] = cf[C_FORCE + j] = u[j] if active else 0.0
        tf[T_S + j] = s[j]
        tf[T_E + j] = e[j]
        tf[T_UREQ + j] = u_req[j]
    cmd.view(np.uint8)[C_ENABLE] = active
    board_status = fb[FB_STATUS]
    tel[T_TICK] = tick
    tel[T_T] = t_ns
    tel[T_BSTAT] = board_status
    tel[T_MTICK] = ints[I_MTICK]
    tel[T_MAGE] = model_age
    tel[T_SPTICK] = sp[SP_TICK] if tracking else -1
    code = (OUTSIDE if outside else 0) | (LIMITED if limited else 0) | motion
    if quiet_tick(running, board_status, pc_alive, has_sp, model_age, outside, limited,
                  lateness_ns, par, motion):
        code |= QUIET
    return code


@njit(SIG_TICK, cache=True, nogil=True)
def servo_tick(tel, fb, sp, tracking, dyn, has_dyn, block, ints, mode, par, est, dt, alpha,
               beta, law, active, running, pc_alive, has_sp, tick, t_ns, lateness_ns,
               cmd):                                                # pragma: no cover
    """One tick of ServoCore with the TrackingObserver and the SlidingModeLaw: _prepare,
    the observer (fed the acceleration tracked; ``dt`` 0: its first measurement, a reset),
    eq. (9) and the limit into ``law`` (rows u_request, u, e, e_dot, s, n), _finish.
    Returns the OUTSIDE | LIMITED | QUIET bits and the motion supervision's (MOTION)."""
    _prepare(tel, fb, sp, tracking, dyn, has_dyn, block, ints, mode, par)
    tf, ff = tel.view(np.float64), fb.view(np.float64)
    l = ff[FB_L:FB_L + 6]
    x, v = est[0], est[1]
    if dt == 0.0:
        for j in range(6):
            x[j] = l[j]
            v[j] = 0.0
    else:
        observer_update(x, v, l, tf[T_SPLDD:T_SPLDD + 6], True, dt, alpha, beta)
    limited = sliding_mode(l, v, tf[T_SPL:T_SPL + 6], tf[T_SPLD:T_SPLD + 6],
                           tf[T_SPLDD:T_SPLDD + 6], block[0:6], block[B_V], block[B_G],
                           par[P_LAM], par[P_INV_SO], par[P_K], par[P_LIMIT], law[2], law[3],
                           law[4], law[5], law[0], law[1])
    return _finish(tel, fb, sp, tracking, block, ints, par, v, law[1], law[4], law[2], law[0],
                   limited, active, running, pc_alive, has_sp, tick, t_ns, lateness_ns, cmd)


@njit(SIG_PREPARE, cache=True, nogil=True)
def servo_prepare(tel, fb, sp, tracking, dyn, has_dyn, block, ints, mode,
                  par):                                             # pragma: no cover
    """_prepare alone (ServoCore with another estimator or law: they run in between)."""
    _prepare(tel, fb, sp, tracking, dyn, has_dyn, block, ints, mode, par)


@njit(SIG_FINISH, cache=True, nogil=True)
def servo_finish(tel, fb, sp, tracking, block, ints, par, l_dot, u, s, e, u_req, limited,
                 active, running, pc_alive, has_sp, tick, t_ns, lateness_ns,
                 cmd):                                              # pragma: no cover
    """_finish alone (see servo_prepare)."""
    return _finish(tel, fb, sp, tracking, block, ints, par, l_dot, u, s, e, u_req, limited,
                   active, running, pc_alive, has_sp, tick, t_ns, lateness_ns, cmd)


# What the DSP finds wrong with a record of the PC's (``_peer`` words the message): the
# first finding, in the order the checks are made; 0: usable.
SP_AHEAD, SP_NOT_FINITE, SP_STROKE, SP_RATE, SP_ACCEL = 1, 2, 3, 4, 5
DYN_VALID, DYN_TICK, DYN_NOT_FINITE, DYN_M, DYN_VG = 1, 2, 3, 4, 5
# Its bounds ``lim`` (float64): the stroke, the rate and acceleration, the model's entries and
# forces; a sum of the floats beyond FINITE (or NaN) has a non-finite or absurd term.
L_LO, L_HI, L_RATE, L_ACCEL, L_M, L_FORCE, L_N = range(7)
FINITE = 1e300
SP_L, SP_LD, SP_LDD = (field_word(_SP, f) for f in ("l_d_m", "l_dot_d_mps", "l_dd_d_mps2"))
D_POSE = field_word(_DYN, "pose_m_rad")


@njit(types.boolean(_F, _I, _I), cache=True, nogil=True)
def sum_finite(f, lo, hi):                                          # pragma: no cover
    """Whether the sum of ``f[lo:hi]``, added in order, is within +-FINITE (not NaN)."""
    s = 0.0
    for i in range(lo, hi):
        s += f[i]
    return -FINITE < s < FINITE


@njit(types.boolean(_F, _I, _I, types.float64), cache=True, nogil=True)
def beyond(f, lo, hi, bound):                                      # pragma: no cover
    """Whether a value of ``f[lo:hi]`` is beyond +-``bound``."""
    for i in range(lo, hi):
        if f[i] > bound or f[i] < -bound:
            return True
    return False


@njit(_I(_W, _I, _I, _F), cache=True, nogil=True)
def setpoint_check(sp, tick, capacity, lim):                        # pragma: no cover
    """The first finding of the setpoint ``sp`` (words) popped for ``tick`` (0: usable): its
    tick beyond ``tick + capacity``, a value not finite, a length outside the stroke, a rate
    or an acceleration beyond its bound (its tick in the past is the caller's: refused)."""
    if sp[SP_TICK] > tick + capacity:
        return SP_AHEAD
    f = sp.view(np.float64)
    if not sum_finite(f, SP_L, SP_LDD + 6):
        return SP_NOT_FINITE
    for j in range(6):
        if f[SP_L + j] < lim[L_LO] or f[SP_L + j] > lim[L_HI]:
            return SP_STROKE
    if beyond(f, SP_LD, SP_LD + 6, lim[L_RATE]):
        return SP_RATE
    if beyond(f, SP_LDD, SP_LDD + 6, lim[L_ACCEL]):
        return SP_ACCEL
    return 0


@njit(_I(_W, _I, _F), cache=True, nogil=True)
def dynamics_check(dyn, tick, lim):                                 # pragma: no cover
    """The first finding of the dynamics record ``dyn`` (words) read at ``tick`` (0: usable;
    an invalid one, ``valid`` 0, is: the servo ignores it): ``valid`` neither 0 nor 1, its tick
    outside -1..tick, a value not finite, M's diagonal not positive or an entry beyond its
    bound, V or G beyond theirs."""
    valid = dyn.view(np.uint8)[D_VALID]
    if valid == 0:
        return 0
    if valid != 1:
        return DYN_VALID
    if not -1 <= dyn[D_TICK] <= tick:
        return DYN_TICK
    f = dyn.view(np.float64)
    if not sum_finite(f, D_POSE, D_G + 6):
        return DYN_NOT_FINITE
    for j in range(6):
        if f[D_M + 7 * j] <= 0.0:
            return DYN_M
    if beyond(f, D_M, D_M + 36, lim[L_M]):
        return DYN_M
    if beyond(f, D_V, D_G + 6, lim[L_FORCE]):
        return DYN_VG
    return 0


# take_setpoint's outcome (the low byte; the setpoints refused as stamped for a past tick
# above it): the setpoint taken; none (the FIFO empty, or a torn slot: the next pop retries);
# the FIFO's head out of range; TAKE_BAD + the setpoint's finding (SP_*).
TAKEN, TAKE_NONE, TAKE_CORRUPT, TAKE_BAD = 0, 1, 2, 2


@njit(_I(_W, _W, _W, _W, _I, _I, _I, _F), cache=True, nogil=True)
def take_setpoint(seg, geo, st, sp, tick, due, capacity, lim):      # pragma: no cover
    """Pop into ``sp`` (words) the ``due``-th setpoint of the FIFO (``seg``, ``geo``, ``st``:
    shared.dpram._kernels.fifo_pop's) stamped for ``tick`` or later, checked
    (setpoint_check); those stamped before are refused and counted, the ``due - 1`` before it
    dropped (a gap's missed periods). Returns ``refused << 8 | outcome``: 0 when it was
    taken and none refused."""
    refused = 0
    for _ in range(geo[G_CAPACITY]):                # one pass over the FIFO at most
        code = fifo_pop(seg, geo, st, sp)
        if code != POP_OK:
            return refused << 8 | (TAKE_CORRUPT if code == POP_CORRUPT else TAKE_NONE)
        if sp[SP_TICK] >= tick:
            finding = setpoint_check(sp, tick, capacity, lim)
            if finding:
                return refused << 8 | (TAKE_BAD + finding)
            due -= 1
            if due <= 0:
                return refused << 8 | TAKEN
        else:
            refused += 1
    return refused << 8 | TAKE_NONE


# peer_scan's vector ``at`` (int64): the segment's word indices of the PC's PID, heartbeat
# stamp, session and command words and of the header's magic; the magic; PID_MAX.
A_PID, A_STAMP, A_SESSION, A_COMMAND, A_MAGIC, A_MAGIC_VALUE, A_PID_MAX, A_N = range(8)


@njit(_I(_W, _W, _W, _W, _I, _I), cache=True, nogil=True)
def peer_scan(seg, at, geo, st, session, last_word):                # pragma: no cover
    """The FIFO's level (0..capacity) when the PC's words are as the last tick left them:
    its PID in 0..PID_MAX, its stamp >= 0, the header's magic, the ``session`` taken and
    the ``last_word`` seen; -1 when any is not, or the level is out of range (the shell then
    looks at each in Python: a new session or command, or a word to name)."""
    pid = seg[at[A_PID]]
    if (pid < 0 or pid > at[A_PID_MAX] or seg[at[A_STAMP]] < 0
            or seg[at[A_MAGIC]] != at[A_MAGIC_VALUE] or seg[at[A_SESSION]] != session
            or seg[at[A_COMMAND]] != last_word):
        return -1
    level = seg[geo[G_HEAD]] - st[S_TAIL]
    return level if 0 <= level <= geo[G_CAPACITY] else -1


LEVEL_BITS = 20             # intake's answer: the level below (a FIFO holds at most 2^16)


@njit(_I(_W, _W, _W, _W, _W, _I, _I, _I, _I, _I, _F), cache=True, nogil=True)
def intake(seg, at, geo, st, sp, session, last_word, tick, due, capacity,
           lim):                                                    # pragma: no cover
    """The tick's look at the PC in one call: peer_scan, then (the words as the last tick
    left them) take_setpoint when ``due``. -1: the words moved (nothing popped); else
    ``take << LEVEL_BITS | level``, the level before the take and take_setpoint's answer
    (0: taken and none refused, or nothing due)."""
    level = peer_scan(seg, at, geo, st, session, last_word)
    if level < 0 or due == 0:
        return level
    return take_setpoint(seg, geo, st, sp, tick, due, capacity, lim) << LEVEL_BITS | level


def warm() -> None:
    """Run each kernel once (a fresh process compiles or loads them here, not in a tick)."""
    z, m = np.zeros(6), np.eye(6)
    observer_update(z.copy(), z.copy(), z, z, True, 1e-3, 0.5, 0.1)
    sliding_mode(z, z, z, z, z, m, z, z, 1.0, 1.0, 1.0, 1.0, *(np.zeros(6) for _ in range(6)))
    outside_or_rate(z, z, z, True, 0.0, 1.0, np.zeros(6))
    plan = np.zeros(R_N_PLAN, np.int64)
    ramp_start(z + 1.0, z, 1.0, 1.0, np.eye(6), 1.0, 1e-3, np.zeros(6), plan)
    ramp_step(z.copy(), z + 1.0, z.copy(), np.zeros(6), plan, 1e-3)
    tel, fb, cmd = (record_words(np.zeros((), d)) for d in (TELEMETRY, BOARD_FEEDBACK,
                                                             BOARD_COMMAND))
    sp, dyn = (record_words(np.zeros((), d)) for d in (SETPOINT, DYNAMICS))
    block, ints = np.zeros((B_ROWS, 6)), np.zeros(I_N, np.int64)
    par, law = np.ones(P_N), np.zeros((6, 6))
    servo_tick(tel, fb, sp, True, dyn, True, block, ints, KEEP, par, np.zeros((2, 6)), 1e-3, 0.5,
               0.1, law, True, True, True, True, 1, 1, 0, cmd)
    servo_prepare(tel, fb, sp, True, dyn, True, block, ints, KEEP, par)
    servo_finish(tel, fb, sp, True, block, ints, par, z, z, z, z, z, False, True, True, True,
                 True, 1, 1, 0, cmd)
    setpoint_check(sp, 0, 1, np.ones(L_N))
    dynamics_check(dyn, 0, np.ones(L_N))
    take_setpoint(np.zeros(64, np.int64), np.zeros(G_N, np.int64), np.zeros(S_N, np.int64),
                  sp, 0, 1, 1, np.ones(L_N))
    peer_scan(np.zeros(64, np.int64), np.zeros(A_N, np.int64), np.zeros(G_N, np.int64),
              np.zeros(S_N, np.int64), 0, 0)
    intake(np.zeros(64, np.int64), np.zeros(A_N, np.int64), np.zeros(G_N, np.int64),
           np.zeros(S_N, np.int64), sp, 0, 0, 0, 1, 1, np.ones(L_N))
