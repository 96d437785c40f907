"""The servo tick: board feedback, setpoint, model, command in; board command, feedback
mailbox and telemetry record out. A deterministic function of its state and inputs: no clock,
no I/O (the loop shell does both; the lock-step tests drive it with a VirtualClock).

One tick (``ServoCore.step``):

1. a new PC command word -> the supervisor (its answer goes out in ``ack_word``);
2. a new valid dynamics record -> the model (M, V, G) the law uses, and its tick; until the
   first, the start model at the homing pose (``model_tick`` -1 says so);
3. the leg rates from the tracking observer (fed the acceleration planned);
4. the target: RUNNING with a setpoint tracks it; every other active state decelerates the
   last target to rest along the jerk-limited stop ramp (``_kernels.ramp_start`` plans it
   for the six legs together, ``ramp_step`` steps it) and holds;
5. the law of eq. (9), the force limit; amplifiers on only in ARMED, RUNNING, HOLD, STOPPING;
6. the motion supervision (following error, DAC readback, a frozen counter, the peak force
   without motion: ``_kernels.supervise_motion``) and the supervisor's checks (board
   faults, stroke, saturation, model age, PC, rest);
7. the servo feedback and telemetry records.

Steps 2-7 but the supervisor's decisions are one compiled call (``_kernels.servo_tick``;
with another estimator or law, ``servo_prepare``, theirs, ``servo_finish``); on a quiet
tick (RUNNING, nothing to act on) the supervisor only clears two counters.

Any exception inside is caught: Fault.INTERNAL is latched, the amplifiers go off (FAULT).
"""

from __future__ import annotations

import numpy as np

from dsp_node import _kernels as K
from dsp_node._estimator import TrackingObserver
from dsp_node._law import Controller, SlidingModeGains, SlidingModeLaw
from dsp_node._supervisor import (
    ACTIVE,
    ARMED,
    F_INTERNAL,
    F_STROKE,
    FAULT,
    RUNNING,
    STOPPING,
    Supervisor,
    SupervisorLimits,
)
from shared.config import observer_bandwidth_hz
from shared.dpram import Command
from shared.records import (
    BOARD_COMMAND,
    BOARD_FEEDBACK,
    DYNAMICS,
    N_LEGS,
    SETPOINT,
    TELEMETRY,
    new_record,
    record_words,
)

_RUN = int(Command.RUN)
_NOTHING = object()
_FOLLOW, _RETARGET, _KEEP = K.FOLLOW, K.RETARGET, K.KEEP


def start_model(config) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """M, V, G of the nominal machine at rest at the homing pose (the law's model until the
    PC's first arrives). By the PC's own cycle (forward kinematics of the pose's leg lengths,
    warm-started at the pose, where it converges at once; then M, V, G at it): the compiled
    dynamics a run has already, not a second kernel (M, V, G of a pose) for a new checkout to
    compile on the DSP's side (pc_host.run._warm; 5.6 s of CPU, docs/running.md)."""
    from shared.dynamics import PcCycle
    from shared.geometry import leg_lengths

    pose = np.asarray(config.hal.homing.reference_pose, dtype=float)
    cycle = PcCycle(config.machine, config.kinematics, pose)
    rec = cycle.new_record()
    cycle.step_into(leg_lengths(config.geometry, pose), np.zeros(6), rec, 0)
    return rec["m_kg"].copy(), rec["v_n"].copy(), rec["g_n"].copy()


class ServoCore:
    """The servo's state and its one tick. Outputs (records of ``shared.records``, owned
    here, overwritten each tick): ``telemetry`` (TELEMETRY), ``feedback`` (its
    SERVO_FEEDBACK part, a view), ``force_n`` (6,) and ``enable``: the tick's forces and
    amplifier enable (``force_n`` is the feedback's ``u_n``, a view; ``command`` below holds
    the same for the board); ``ack_word`` / ``ack_result`` (the
    command answered this tick; None: none). Views into ``telemetry`` for the shell:
    ``true_l_m``, ``true_pose_m_rad``.

    ``law`` and ``estimator`` may be replaced; the tick is one compiled call for the
    SlidingModeLaw it was built with and a TrackingObserver, three calls otherwise.

    ``command``: the BOARD_COMMAND record of the tick (its forces ``force_n`` and ``enable``,
    written by the same call; aux_v left at 0), for the shell to hand to the board as it
    is: no copy on the 1 ms path."""

    def __init__(self, config, model: tuple | None = None, controller: Controller | None = None):
        period_ns = config.dsp.period_ns
        self.period_ns = period_ns
        self.supervisor = sup = Supervisor(SupervisorLimits(config.supervisor, config.machine,
                                                            period_ns))
        self.law = controller or SlidingModeLaw(SlidingModeGains.of(config.control),
                                                config.actuator.force_peak_n)
        self.estimator = TrackingObserver(observer_bandwidth_hz(config.control, period_ns),
                                          period_ns)
        # The tick's own state in one block (rows: _kernels.B_*: M (6), V, G, the target, the
        # legs clipped inside the soft limits, a scratch row, the stop ramp's, the motion
        # supervision's), for one call.
        self._block = block = np.zeros((K.B_ROWS, N_LEGS))
        self.m_kg, self.v_n, self.g_n = block[:6], block[K.B_V], block[K.B_G]
        self.hold_l_m, self._clipped = block[K.B_HOLD], block[K.B_CLIP]
        self.ramp_rate_mps, self.ramp_acc_mps2 = block[K.B_RV], block[K.B_RA]
        m, v, g = model if model is not None else start_model(config)
        self.m_kg[...], self.v_n[:], self.g_n[:] = m, v, g
        self._ints = np.zeros(K.I_N, np.int64)        # _kernels.I_*
        self._ints[K.I_MTICK] = -1                    # the model's tick (-1: the start model)
        self.tick = 0
        self.setpoints_skipped = 0    # setpoints of the deadlines a gap missed, dropped
        self._last_word = 0
        self.ack_word: int | None = None
        self.ack_result = 0
        self.enable = False
        self.telemetry = tel = new_record(TELEMETRY)
        self.feedback = tel["feedback"]
        self._tel = record_words(tel)
        self._tel4 = tel.reshape(1).view(np.int32)
        fb, sp = tel["feedback"], tel["setpoint"]
        self.force_n = fb["u_n"]         # the board command's forces: the telemetry's u_n
        self.command = new_record(BOARD_COMMAND)
        self._cmd = record_words(self.command)
        self._cmd_force, self._cmd_enable = self.command["force_n"], self.command["enable"]
        self._sp_l, self._sp_ld, self._sp_ldd = sp["l_d_m"], sp["l_dot_d_mps"], sp["l_dd_d_mps2"]
        # Views the shell fills (bound once: indexing a record makes a new view each time).
        self.true_l_m, self.true_pose_m_rad = tel["true_l_m"], tel["true_pose_m_rad"]
        lim, law = sup.limits, self.law
        par = np.zeros(K.P_N)
        par[K.P_LO], par[K.P_HI] = lim.stroke_lo_m, lim.stroke_hi_m
        par[K.P_STALE], par[K.P_MAX_AGE] = lim.stale_ticks, lim.max_age_ticks
        par[K.P_ALLOW], par[K.P_PERIOD] = lim.overrun_allowance, period_ns
        par[K.P_DECEL], par[K.P_JERK] = lim.stop_decel_mps2, lim.stop_jerk_mps3
        par[K.P_FSTEP] = lim.stop_force_step_n
        par[K.P_FERR], par[K.P_MIN_FERR] = lim.ferror_m, lim.min_ferror_m
        par[K.P_VMAX] = config.actuator.speed_max_mps
        par[K.P_V_PER_N] = 1.0 / config.hal.scaling.force_per_volt_n_per_v
        par[K.P_DAC_TOL] = lim.dac_tolerance_v
        par[K.P_FROZEN_V], par[K.P_FROZEN_N] = lim.frozen_speed_mps, lim.frozen_ticks
        par[K.P_NOMO_N] = lim.no_motion_ticks
        par[K.P_LIMIT] = config.actuator.force_peak_n
        if isinstance(law, SlidingModeLaw):       # the fused tick's law: its gains in ``par``
            gains = law.gains
            par[K.P_LAM], par[K.P_INV_SO] = gains.lambda_rad_s, 1.0 / gains.s_o_mps
            par[K.P_K], par[K.P_LIMIT] = gains.k_n_per_kg, law.force_limit_n
        self._par, self._par_law = par, law
        # The records the caller hands in, as int64 views, kept while it hands in the same.
        self._fb_in, self._sp_in, self._dyn_in = (
            [_NOTHING, None, d, own, record_words(own)]
            for d, own in ((d, new_record(d)) for d in (BOARD_FEEDBACK, SETPOINT, DYNAMICS)))
        self._none_sp, self._none_dyn = self._sp_in[4], self._dyn_in[4]   # no input: unread

    @property
    def model_tick(self) -> int:
        """Tick of the dynamics model in use (-1: the start model)."""
        return int(self._ints[K.I_MTICK])

    @property
    def ramping(self) -> bool:
        """The target is decelerating along the stop ramp (HOLD, STOPPING: not yet at rest)."""
        return bool(self._ints[K.I_RAMPING])

    @property
    def state(self) -> int:
        return self.supervisor.state

    @property
    def faults(self) -> int:
        return self.supervisor.faults

    def fault_internal(self) -> None:
        """A bug of the tick's or the shell's: FAULT with INTERNAL, no force, amplifiers off."""
        self.supervisor.latch(F_INTERNAL, FAULT)
        self._drive(False)

    def wants_setpoint(self, command_word: int) -> bool:
        """Whether this tick consumes a setpoint: RUNNING, or a new RUN about to be taken
        (the shell pops the FIFO only then, so that the PC may fill it ahead of RUN)."""
        return self.supervisor.state == RUNNING or (
            command_word != self._last_word and command_word & 0xFF == _RUN)

    def setpoints_due(self, command_word: int, lateness_ns: int) -> int:
        """How many setpoints the shell pops this tick, the last one tracked: 0 when the
        servo consumes none (``wants_setpoint``); 1; RUNNING after a gap, one more for each
        deadline it missed. The setpoints are for consecutive periods and the plant moved on
        through the gap (with the old command): tracking the next in the FIFO would put the
        target the gap's worth of motion behind the platform (a 20 ms gap at 0.18 m/s: 3.3 mm,
        156 N in one tick); the missed ones are dropped (``setpoints_skipped``) and the
        trajectory goes on where time is."""
        if self.supervisor.state == RUNNING:
            missed = lateness_ns // self.period_ns
            if missed > 0:
                self.setpoints_skipped += missed
                return 1 + missed
            return 1
        return 1 if self.wants_setpoint(command_word) else 0

    def step(self, fb, setpoint, dynamics, command_word: int, pc_alive: bool, t_ns: int,
             lateness_ns: int = 0, overruns: int = 0, fifo_level: int = 0) -> None:
        """One tick. ``fb``: the board's BOARD_FEEDBACK record; ``setpoint``: a SETPOINT
        record or None; ``dynamics``: a new DYNAMICS record or None; ``command_word``: the
        PC's (shared.dpram); ``pc_alive``; ``t_ns`` the tick's time; ``lateness_ns``,
        ``overruns`` and ``fifo_level`` only go into the status and the overrun check."""
        try:
            self._step(fb, setpoint, dynamics, command_word, pc_alive, t_ns, lateness_ns)
        except Exception:              # a bug of ours: latch it, amplifiers off, carry on
            self.fault_internal()
        tel, sup = self._tel, self.supervisor
        self._tel4[_T_STATE4] = sup.state
        tel[_T_FAULTS] = sup.faults
        tel[_T_LATE] = lateness_ns
        tel[_T_OVER] = overruns
        self._tel4[_T_FIFO4] = fifo_level
        self.tick += 1

    @staticmethod
    def _words(slot: list, rec) -> np.ndarray:
        """The int64 view of the caller's record ``rec``; ``slot``: [the record last seen,
        its view, the dtype, this core's own record, its view]. The cached view while the
        caller hands in the same object; a new one for another 0-d record of the dtype; else
        a copy into the core's own (a row of a trace array, say; raises on a wrong one)."""
        if rec is slot[0]:
            return slot[1]
        if (isinstance(rec, np.ndarray) and rec.shape == () and rec.dtype == slot[2]
                and rec.flags.c_contiguous):
            slot[0], slot[1] = rec, record_words(rec)
            return slot[1]
        if not (isinstance(rec, (np.ndarray, np.void)) and rec.dtype == slot[2]):
            raise TypeError(f"servo input: found {type(rec).__name__}, expected a record "
                            f"of dtype {slot[2]}")
        slot[3][...] = rec
        return slot[4]

    def _step(self, fb, setpoint, dynamics, word, pc_alive, t_ns, lateness_ns) -> None:
        sup, law, est = self.supervisor, self.law, self.estimator
        sup.entered = False
        self.ack_word = None
        if word != self._last_word:
            self._last_word = word
            self.ack_word, self.ack_result = word, sup.command(word & 0xFF)
        slot = self._fb_in            # the same record as last tick: its view (inline)
        fbw = slot[1] if fb is slot[0] else self._words(slot, fb)
        has_sp = setpoint is not None
        slot = self._sp_in
        spw = ((slot[1] if setpoint is slot[0] else self._words(slot, setpoint)) if has_sp
               else self._none_sp)
        has_dyn = dynamics is not None
        slot = self._dyn_in
        dynw = ((slot[1] if dynamics is slot[0] else self._words(slot, dynamics)) if has_dyn
                else self._none_dyn)
        state = sup.state
        running = state == RUNNING
        tracking = running and has_sp
        active = state in ACTIVE
        if not active:
            mode = _FOLLOW           # amplifiers off: the target follows the legs
        elif sup.entered and state == ARMED:
            mode = _RETARGET         # armed: hold where it stands; HOLD keeps the last l_d
        else:
            mode = _KEEP
        tick, block, ints, par = self.tick, self._block, self._ints, self._par
        if type(law) is SlidingModeLaw and law is self._par_law and type(est) is TrackingObserver:
            dt = est.advance(t_ns)
            code = K.servo_tick(self._tel, fbw, spw, tracking, dynw, has_dyn, block, ints, mode,
                                par, est.state, dt, est.alpha, est.beta, law.out, active,
                                running, pc_alive, has_sp, tick, t_ns, lateness_ns, self._cmd)
        else:                        # another estimator or law: they run in between
            K.servo_prepare(self._tel, fbw, spw, tracking, dynw, has_dyn, block, ints, mode,
                            par)
            l_m = fbw[K.FB_L:K.FB_L + N_LEGS].view(np.float64)
            l_dot = est.update(l_m, t_ns, self._sp_ldd)
            limited = bool(law.step(l_m, l_dot, self._sp_l, self._sp_ld, self._sp_ldd,
                                    self.m_kg, self.v_n, self.g_n))
            code = K.servo_finish(self._tel, fbw, spw, tracking, block, ints, par, l_dot,
                                  law.u_n, law.s_mps, law.e_m, law.u_request_n, limited,
                                  active, running, pc_alive, has_sp, tick, t_ns, lateness_ns,
                                  self._cmd)
        self.enable = active
        if code & _QUIET:            # RUNNING and nothing to act on: the supervisor's counters
            sup.quiet()
            return
        tel = self._tel
        sup.check(int(tel[_T_BSTAT]), pc_alive, has_sp, int(tel[_T_MAGE]),
                  bool(code & _OUTSIDE), bool(code & _LIMITED), float(block[K.B_SCRATCH, 0]),
                  lateness_ns // self.period_ns, bool(ints[K.I_RAMPING]), code & K.MOTION)
        if sup.entered and sup.state == STOPPING and sup.faults & F_STROKE:
            # Hold inside the soft limits, not beyond: no ramp further out.
            self.hold_l_m[:] = self._clipped
            self.ramp_rate_mps[:] = self.ramp_acc_mps2[:] = 0.0
            ints[K.I_TRACKED] = ints[K.I_RAMPING] = 0
            ints[K.I_PLAN:K.I_PLAN + K.R_N_PLAN] = 0      # and no plan left to step
        on = sup.state in ACTIVE
        if on != active:             # the check switched the amplifiers (the tick assumed not)
            self._drive(on)

    def _drive(self, on: bool) -> None:
        """The amplifiers switched outside the compiled tick: on with the law's force, or
        off with none, in the telemetry and the board command alike."""
        self.enable = on
        self._cmd_enable[...] = on
        if on:
            self.force_n[:] = self.law.u_n
        else:
            self.force_n[:] = 0.0
        self._cmd_force[:] = self.force_n


_QUIET, _OUTSIDE, _LIMITED = K.QUIET, K.OUTSIDE, K.LIMITED
_T_STATE4, _T_FIFO4, _T_FAULTS = K.T_STATE4, K.T_FIFO4, K.T_FAULTS
_T_LATE, _T_OVER, _T_BSTAT, _T_MAGE = K.T_LATE, K.T_OVER, K.T_BSTAT, K.T_MAGE
