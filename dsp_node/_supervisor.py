"""The servo's supervisor: its states, the commands it accepts and the causes it latches.

States are shared.servo_states.ServoState, causes shared.servo_states.Fault (latched in the
fault word until the next ARM, or a reset from FAULT). Transitions (docs/servo.md has the
table):

    BOOT -> IDLE            the first tick served
    IDLE -> ARMED           ARM (clears the fault word of the last run); hold where it stands
    ARMED, HOLD -> RUNNING  RUN: track the setpoint FIFO
    RUNNING, ARMED -> HOLD  HOLD; FIFO underflow; dynamics too old; PC heartbeat lost
    HOLD -> STOPPING        the PC still lost after pc_lost_stop_s
    any active -> STOPPING  STOP; soft stroke limit; force saturation for saturation_time_s;
                            a following error beyond its speed-scaled limit (FOLLOWING_ERROR)
    STOPPING -> IDLE        at rest (every rate below rest_speed for rest_time_s), or the
                            stop timed out: amplifiers off, the brakes hold
    any -> FAULT            a board fault (I/O, watchdog, amplifier, encoder), EMERGENCY_STOP
                            or an internal error: amplifiers off at once
    any active -> FAULT     a leg not under control (DAC_READBACK, ENCODER_FROZEN,
                            FORCE_NO_MOTION: _kernels.supervise_motion): amplifiers off and
                            brakes on at once, no servoing it through a stop
    FAULT -> IDLE           STOP: the faults are reset (the board's too, by the shell)

Host gaps (docs/servo.md, "Timing and the overrun policy"): in IDLE the amplifiers are off
and the brakes hold, so a watchdog bite (the only board fault a gap causes) is counted in
``idle_rearms`` and the board re-armed (``reset_board``), not latched, and a missed deadline
is only counted by the shell; with the amplifiers on, a bite is a FAULT and a wake-up that
missed more than ``overrun_allowance`` deadlines latches OVERRUN (a warning).

Plain ints on the hot path (IntEnum arithmetic costs about a microsecond a go).
"""

from __future__ import annotations

from shared.clock import seconds_to_ticks
from shared.dpram import Command, CommandResult
from shared.servo_states import Fault, ServoState

BOOT, IDLE, ARMED, RUNNING, HOLD, STOPPING, FAULT = (int(s) for s in ServoState)
ACTIVE = frozenset((ARMED, RUNNING, HOLD, STOPPING))     # amplifiers on
_ARM, _RUN, _HOLD, _STOP, _ESTOP = (int(c) for c in (Command.ARM, Command.RUN, Command.HOLD,
                                                     Command.STOP, Command.EMERGENCY_STOP))
ACCEPTED, REFUSED = int(CommandResult.ACCEPTED), int(CommandResult.REFUSED)
F_STROKE, F_SAT, F_STALE, F_OLD, F_FIFO, F_PC, F_ESTOP, F_OVERRUN, F_INTERNAL, F_WATCHDOG = (
    int(f) for f in (Fault.STROKE_LIMIT, Fault.SATURATION, Fault.MODEL_STALE,
                     Fault.MODEL_TOO_OLD, Fault.FIFO_UNDERFLOW, Fault.PC_LOST,
                     Fault.EMERGENCY_STOP, Fault.OVERRUN, Fault.INTERNAL,
                     Fault.BOARD_WATCHDOG))
F_FERROR, F_DAC, F_NO_MOTION, F_FROZEN = (int(f) for f in (
    Fault.FOLLOWING_ERROR, Fault.DAC_READBACK, Fault.FORCE_NO_MOTION, Fault.ENCODER_FROZEN))
# The motion supervision's findings (dsp_node._kernels.supervise_motion's bits, the same
# values: the kernels import nothing of this module) and what each latches. A leg whose
# command does not reach its drive, whose counter stands still or that does not move under
# the peak force is not under control: FAULT, amplifiers off and brakes on at once (no
# servoing it through a stop). A following error with the loop intact: the ramped stop.
M_FERROR, M_DAC, M_FROZEN, M_NO_MOTION = 8, 16, 32, 64
UNCONTROLLABLE = ((M_DAC, F_DAC), (M_FROZEN, F_FROZEN), (M_NO_MOTION, F_NO_MOTION))
# [supervisor] stop_jerk_mps3 = 0: the stop's deceleration is reached in this time.
STOP_JERK_RISE_S = 0.02
# hal.Status's sticky bits are the fault word's first four, bit for bit (a test holds it).
BOARD_FAULTS = Fault.board()


class SupervisorLimits:
    """``[supervisor]`` turned into ticks of the servo period (and metres)."""

    def __init__(self, sup, machine, period_ns: int):
        def ticks(s: float) -> int:
            return max(1, seconds_to_ticks(s, period_ns))

        geometry, actuator = machine.geometry, machine.actuator
        self.stop_decel_mps2 = sup.stop_decel_mps2 or actuator.acceleration_max_mps2
        self.stop_jerk_mps3 = sup.stop_jerk_mps3 or self.stop_decel_mps2 / STOP_JERK_RISE_S
        self.stop_force_step_n = sup.stop_force_step_n
        self.stroke_lo_m = geometry.leg_length_min_m + sup.stroke_margin_m
        self.stroke_hi_m = geometry.leg_length_max_m - sup.stroke_margin_m
        self.saturation_ticks = ticks(sup.saturation_time_s)
        self.stale_ticks = ticks(sup.model_stale_s)
        self.max_age_ticks = ticks(sup.model_max_age_s)
        self.pc_lost_stop_ticks = ticks(sup.pc_lost_stop_s)
        self.rest_speed_mps = sup.rest_speed_mps
        self.rest_ticks = ticks(sup.rest_time_s)
        self.stop_timeout_ticks = ticks(sup.stop_timeout_s)
        self.overrun_allowance = sup.overrun_allowance
        self.ferror_m, self.min_ferror_m = sup.ferror_m, sup.min_ferror_m
        self.dac_tolerance_v = sup.dac_tolerance_v
        self.frozen_speed_mps, self.frozen_ticks = sup.frozen_speed_mps, sup.frozen_ticks
        self.no_motion_ticks = sup.no_motion_ticks


class Supervisor:
    """The state, the fault word and the counters the transitions need; no clock, no I/O.

    The servo calls ``command`` for a new command word, then ``check`` once a tick with what
    the tick saw; both change ``state`` and ``faults``. ``reset_board`` is set when the
    shell is to reset the board's sticky faults and re-arm it: a reset from FAULT, or a
    watchdog bite in IDLE (counted in ``idle_rearms``).
    """

    def __init__(self, limits: SupervisorLimits):
        self.limits = limits
        self.state = BOOT
        self.faults = 0
        self.reset_board = False
        self.idle_rearms = 0          # watchdog bites in IDLE: re-armed, not latched
        self.entered = False          # the state changed this tick (the servo re-targets)
        self._sat_ticks = 0
        self._pc_lost_ticks = 0
        self._rest_ticks = 0
        self._stop_ticks = 0

    def _go(self, state: int) -> None:
        if state != self.state:
            self.state = state
            self.entered = True
            self._rest_ticks = self._stop_ticks = self._pc_lost_ticks = 0
            if state != RUNNING:
                self._sat_ticks = 0

    def latch(self, fault: int, state: int | None = None) -> None:
        """Latch ``fault``; go to ``state`` (a FAULT is left only by a reset: going to FAULT
        always works, any other state is not entered from FAULT)."""
        self.faults |= fault
        if state is not None and (self.state != FAULT or state == FAULT):
            self._go(state)

    def command(self, command: int) -> int:
        """Act on a PC command (shared.dpram.Command value); ACCEPTED or REFUSED."""
        st = self.state
        if command == _ESTOP:
            self.faults |= F_ESTOP
            self._go(FAULT)
        elif command == _ARM and st == IDLE:
            self.faults = 0
            self._go(ARMED)
        elif command == _RUN and (st == ARMED or st == HOLD):
            self._go(RUNNING)
        elif command == _HOLD and (st == ARMED or st == RUNNING or st == HOLD):
            self._go(HOLD)
        elif command == _STOP and st in ACTIVE:
            self._go(STOPPING)
        elif command == _STOP and st == IDLE:
            pass
        elif command == _STOP and st == FAULT:
            self.faults = 0
            self.reset_board = True
            self._go(IDLE)
        else:
            return REFUSED
        return ACCEPTED

    def quiet(self) -> None:
        """``check`` on a tick the servo's kernel found quiet (``_kernels.quiet_tick``:
        RUNNING, nothing to act on): all it does then is clear the two counters."""
        self._sat_ticks = 0
        self._pc_lost_ticks = 0

    def check(self, board_status: int, pc_alive: bool, has_setpoint: bool, model_age: int,
              outside_stroke: bool, limited: bool, max_rate_mps: float, missed: int,
              ramping: bool = False, motion: int = 0) -> None:
        """One tick's supervision (after the law ran on what the tick had); ``ramping``:
        the target still decelerates along the stop ramp (not at rest however slow);
        ``motion``: the motion supervision's bits (M_*)."""
        lim = self.limits
        if self.state == BOOT:
            self._go(IDLE)
        if missed > lim.overrun_allowance and self.state in ACTIVE:
            self.faults |= F_OVERRUN          # a warning: the watchdog acts on long gaps
        board = board_status & BOARD_FAULTS
        if board == F_WATCHDOG and self.state == IDLE:
            # Amplifiers off, brakes on: a host gap outlasted the watchdog and nothing moved.
            self.idle_rearms += 1
            self.reset_board = True
        elif board:
            self.latch(board, FAULT)
        st = self.state
        if st not in ACTIVE:
            return
        if motion:
            for bit, fault in UNCONTROLLABLE:
                if motion & bit:
                    self.latch(fault, FAULT)
            if self.state == FAULT:
                return
            # Holding inside the soft limits pulls a leg back by up to the stroke margin.
            if motion & M_FERROR and not self.faults & F_STROKE:
                self.latch(F_FERROR, STOPPING)
        if outside_stroke:
            self.latch(F_STROKE, STOPPING)
        if limited and st == RUNNING:
            self._sat_ticks += 1
            if self._sat_ticks >= lim.saturation_ticks:
                self.latch(F_SAT, STOPPING)
        else:
            self._sat_ticks = 0
        if st == RUNNING:
            if not has_setpoint:
                self.latch(F_FIFO, HOLD)
            if model_age > lim.max_age_ticks:
                self.latch(F_OLD, HOLD)
            elif model_age > lim.stale_ticks:
                self.faults |= F_STALE
        if not pc_alive and self.state in (ARMED, RUNNING, HOLD):
            if not self.faults & F_PC or self.state != HOLD:
                self.latch(F_PC, HOLD)
            self._pc_lost_ticks += 1
            if self._pc_lost_ticks > lim.pc_lost_stop_ticks:
                self._go(STOPPING)
        elif pc_alive:
            self._pc_lost_ticks = 0
        if self.state == STOPPING:
            self._stop_ticks += 1
            at_rest = max_rate_mps < lim.rest_speed_mps and not ramping
            self._rest_ticks = self._rest_ticks + 1 if at_rest else 0
            if self._rest_ticks >= lim.rest_ticks or self._stop_ticks >= lim.stop_timeout_ticks:
                self._go(IDLE)
