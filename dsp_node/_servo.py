"""The servo tick: board feedback, setpoint, model, command in; board command, feedback
mailbox and telemetry record out. A deterministic function of its state and inputs: no clock,
no I/O (the loop shell does both; the lock-step tests drive it with a VirtualClock).

One tick (``ServoCore.step``):

1. a new PC command word -> the supervisor (its answer goes out in ``ack_word``);
2. a new valid dynamics record -> the model (M, V, G) the law uses, and its tick; until the
   first, the start model at the homing pose (``model_tick`` -1 says so);
3. the leg rates from the tracking observer (fed the acceleration planned);
4. the target: RUNNING with a setpoint tracks it; every other active state holds the last
   commanded position with zero desired velocity (never a jump);
5. the law of eq. (9), the force limit; amplifiers on only in ARMED, RUNNING, HOLD, STOPPING;
6. the supervisor's checks (board faults, stroke, saturation, model age, PC, rest);
7. the servo feedback and telemetry records.

Any exception inside is caught: Fault.INTERNAL is latched, the amplifiers go off (FAULT).
"""

from __future__ import annotations

import numpy as np

from dsp_node._estimator import TrackingObserver
from dsp_node._kernels import outside_or_rate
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
from shared.dpram import Command
from shared.records import N_LEGS, TELEMETRY, new_record

_RUN = int(Command.RUN)


def start_model(config) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """M, V, G of the nominal machine at rest at the homing pose (the law's model until the
    PC's first arrives)."""
    from shared.dynamics import DynamicsModel

    return DynamicsModel(config.machine).mvg(config.hal.homing.reference_pose, np.zeros(6))


class ServoCore:
    """The servo's state and its one tick. Outputs (records of ``shared.records``, owned
    here, overwritten each tick): ``telemetry`` (TELEMETRY), ``feedback`` (its
    SERVO_FEEDBACK part, a view), ``force_n`` (6,) and ``enable`` for the board command;
    ``ack_word`` / ``ack_result`` (the command answered this tick; None: none). Views into
    ``telemetry`` for the shell: ``status`` (SERVO_STATUS), ``true_l_m``, ``true_pose_m_rad``."""

    def __init__(self, config, model: tuple | None = None, controller: Controller | None = None):
        period_ns = config.dsp.period_ns
        self.period_ns = period_ns
        self.supervisor = Supervisor(SupervisorLimits(config.supervisor, config.geometry,
                                                      period_ns))
        self.law = controller or SlidingModeLaw(SlidingModeGains.of(config.control),
                                                config.actuator.force_peak_n)
        self.estimator = TrackingObserver(
            min(config.control.estimator_bandwidth_hz, 1e9 / period_ns / 5), period_ns)
        m, v, g = model if model is not None else start_model(config)
        self.m_kg, self.v_n, self.g_n = (np.array(m, float), np.array(v, float),
                                         np.array(g, float))
        self.model_tick = -1
        self.tick = 0
        self.hold_l_m = np.zeros(N_LEGS)
        self._clipped = np.zeros(N_LEGS)
        self._last_word = 0
        self.ack_word: int | None = None
        self.ack_result = 0
        self.force_n = np.zeros(N_LEGS)
        self.enable = False
        self.telemetry = tel = new_record(TELEMETRY)
        self.feedback = tel["feedback"]
        fb, st, sp = tel["feedback"], tel["status"], tel["setpoint"]
        self._fb_l, self._fb_ld, self._fb_u = fb["l_m"], fb["l_dot_mps"], fb["u_n"]
        self._fb_s, self._fb_e = fb["s_mps"], fb["e_m"]
        self._sp_l, self._sp_ld, self._sp_ldd = sp["l_d_m"], sp["l_dot_d_mps"], sp["l_dd_d_mps2"]
        self._u_req = tel["u_request_n"]
        self._fb, self._st, self._sp = fb, st, sp
        # Views the shell fills (bound once: indexing a record makes a new view each time).
        self.status = st
        self.true_l_m, self.true_pose_m_rad = tel["true_l_m"], tel["true_pose_m_rad"]

    @property
    def state(self) -> int:
        return self.supervisor.state

    @property
    def faults(self) -> int:
        return self.supervisor.faults

    def fault_internal(self) -> None:
        """A bug of the tick's or the shell's: FAULT with INTERNAL, no force, amplifiers off."""
        self.supervisor.latch(F_INTERNAL, FAULT)
        self.force_n[:] = 0.0
        self.enable = False

    def wants_setpoint(self, command_word: int) -> bool:
        """Whether this tick consumes a setpoint: RUNNING, or a new RUN about to be taken
        (the shell pops the FIFO only then, so that the PC may fill it ahead of RUN)."""
        return self.supervisor.state == RUNNING or (
            command_word != self._last_word and command_word & 0xFF == _RUN)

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
        st, out = self._st, self._fb
        out["state"] = self.supervisor.state
        out["faults"] = self.supervisor.faults
        st["lateness_ns"] = lateness_ns
        st["overruns"] = overruns
        st["fifo_level"] = fifo_level
        self.tick += 1

    def _step(self, fb, setpoint, dynamics, word, pc_alive, t_ns, lateness_ns) -> None:
        sup, law = self.supervisor, self.law
        sup.entered = False
        self.ack_word = None
        if word != self._last_word:
            self._last_word = word
            self.ack_word, self.ack_result = word, sup.command(word & 0xFF)
        if dynamics is not None and dynamics["valid"]:
            self.m_kg[...] = dynamics["m_kg"]
            self.v_n[:] = dynamics["v_n"]
            self.g_n[:] = dynamics["g_n"]
            self.model_tick = int(dynamics["tick"])
        l_m = fb["leg_length_m"]
        tracking = sup.state == RUNNING and setpoint is not None
        if sup.state not in ACTIVE:
            self.hold_l_m[:] = l_m   # amplifiers off: the target follows the legs
        elif sup.entered and sup.state == ARMED:
            self._retarget(l_m)      # armed: hold where it stands; HOLD keeps the last l_d
        if tracking:
            self._sp[...] = setpoint
            self.hold_l_m[:] = self._sp_l
        else:
            self._sp["tick"] = -1
            self._sp_l[:] = self.hold_l_m
            self._sp_ld[:] = 0.0
            self._sp_ldd[:] = 0.0
        l_dot = self.estimator.update(l_m, t_ns, self._sp_ldd)
        limited = law.step(l_m, l_dot, self._sp_l, self._sp_ld, self._sp_ldd,
                           self.m_kg, self.v_n, self.g_n)
        lim = sup.limits
        outside, max_rate = outside_or_rate(l_m, l_dot, self._sp_l, tracking, lim.stroke_lo_m,
                                            lim.stroke_hi_m, self._clipped)
        model_age = self.tick - self.model_tick
        sup.check(int(fb["status"]), pc_alive, setpoint is not None, model_age, outside,
                  limited, max_rate, lateness_ns // self.period_ns)
        if sup.entered and sup.state == STOPPING and sup.faults & F_STROKE:
            self.hold_l_m[:] = self._clipped   # hold inside the soft limits, not beyond
        on = sup.state in ACTIVE
        self.enable = on
        if on:
            self.force_n[:] = law.u_n
        else:
            self.force_n[:] = 0.0
        out, st = self._fb, self._st
        out["tick"] = self.tick
        out["t_ns"] = t_ns
        self._fb_l[:] = l_m
        self._fb_ld[:] = l_dot
        self._fb_u[:] = self.force_n
        self._fb_s[:] = law.s_mps
        self._fb_e[:] = law.e_m
        self._u_req[:] = law.u_request_n
        st["board_status"] = fb["status"]
        st["model_tick"] = self.model_tick
        st["model_age_ticks"] = model_age
        st["setpoint_tick"] = setpoint["tick"] if tracking else -1

    def _retarget(self, l_m) -> None:
        """Hold where the legs are (inside the soft stroke limits)."""
        lim = self.supervisor.limits
        np.clip(l_m, lim.stroke_lo_m, lim.stroke_hi_m, out=self.hold_l_m)
