"""Per-tick records: everything that crosses a boundary every servo tick, declared once.

Each record is a numpy structured dtype with the unit in every field name (``_m``, ``_mps``,
``_n``, ``_ns``, ...; ``counts``, ``ticks`` and bit masks are their own unit). The board's
Feedback and Command, the dual-port RAM's blocks, the lock-step harness, golden traces (an
array of records per run: ``np.zeros(n, SETPOINT)``), the telemetry codec and the servo step
use these dtypes, as views or copies, so that a field is added in one place.

Layouts are ``align=True`` (every field on its natural boundary, so that a record in shared
memory is read and written field by field without straddling words) and native-endian;
``LAYOUT_VERSION`` changes whenever any layout here changes, so that two processes built from
different sources refuse each other instead of misreading (the dual-port RAM checks it).

Legs are indexed 0..5 inside every array (users see 1..6: ``shared.names``).
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

# The paper's DSP board (Table 1): six counters, eight DACs, sixteen ADCs; six legs.
N_LEGS = 6
N_COUNTERS = 6
N_DAC = 8
N_ADC = 16
N_SPARE_DAC = N_DAC - N_LEGS
# Its converters and counters: programmable 24-bit counters, 12-bit DACs and ADCs of +-10 V,
# an 18-bit timer (the config's rules and the HAL both need these: defined here, once).
COUNTER_BITS = 24
DAC_BITS = 12
ADC_BITS = 12
FULL_SCALE_V = 10.0
TIMER_BITS = 18

LAYOUT_VERSION = 2      # 2: SERVO_STATUS.host_paused_ns

_I8, _I4, _U8, _F8 = np.int64, np.int32, np.uint64, np.float64
_LEGS = (N_LEGS,)


def _record(fields: list[tuple]) -> np.dtype:
    return np.dtype(fields, align=True)


# One board read (hal.Board.read): what the DSP knows of the machine this tick.
BOARD_FEEDBACK = _record([
    ("t_ns", _I8),                      # the read's time (the caller's clock)
    ("period_ns", _I8),                 # the servo period the read was made for
    ("leg_length_m", _F8, _LEGS),       # joint centre to joint centre, from the counters
    ("counts", _I8, _LEGS),             # unwrapped (wide) counter values
    ("raw_counts", _I8, _LEGS),         # the 24-bit counter values as read
    ("adc_v", _F8, (N_ADC,)),           # every ADC input
    ("motor_current_a", _F8, _LEGS),    # current monitors (ADC 0..5)
    ("dac_v", _F8, (N_DAC,)),           # DAC outputs as they are (readback)
    ("timer_ticks", _I8),               # the 18-bit board timer
    ("amp_enabled", _I8),               # bit i: amplifier of leg i+1 enabled
    ("amp_fault_mask", _I8),            # bit i: amplifier of leg i+1 reports a fault
    ("encoder_fault_mask", _I8),        # bit i: counter of leg i+1 moved implausibly
    ("status", _I8),                    # hal.Status bits
])

# One board write (hal.Board.write).
BOARD_COMMAND = _record([
    ("force_n", _F8, _LEGS),            # leg forces asked for (clipped at the peak force)
    ("aux_v", _F8, (N_SPARE_DAC,)),     # the spare DAC channels 6..7
    ("enable", np.bool_),               # amplifiers on
])

# One entry of the setpoint FIFO, PC -> DSP: the desired leg motion for one tick.
SETPOINT = _record([
    ("tick", _I8),                      # the DSP tick it is for
    ("l_d_m", _F8, _LEGS),              # desired leg lengths
    ("l_dot_d_mps", _F8, _LEGS),        # desired leg rates
    ("l_dd_d_mps2", _F8, _LEGS),        # desired leg accelerations
])

# The dynamics mailbox, PC -> DSP: the nominal model of eq. (6) at the measured pose.
DYNAMICS = _record([
    ("tick", _I8),                      # DSP tick of the feedback the model was computed from
    ("pose_m_rad", _F8, _LEGS),         # X = [x, y, z, alpha, beta, gamma] by forward kinematics
    ("pose_rate", _F8, _LEGS),          # X_dot, m/s and rad/s (angle rates)
    ("m_kg", _F8, (N_LEGS, N_LEGS)),    # M: inertia in leg coordinates (incl. m_a)
    ("v_n", _F8, _LEGS),                # V: Coriolis, centrifugal and c l_dot
    ("g_n", _F8, _LEGS),                # G: gravity
    ("fk_status", _I4),                 # shared.kinematics.FkStatus of the solve
    ("fk_iterations", _I4),             # Newton steps taken
    ("fk_residual_m", _F8),             # max |l(X) - l_measured|
    ("valid", np.uint8),                # 1: usable; 0: FK failed or singular (fields stale)
    ("compute_ns", _I8),                # time the PC took for this model
])

# The feedback mailbox, DSP -> PC: the latest tick of the servo as the PC needs it.
SERVO_FEEDBACK = _record([
    ("tick", _I8),                      # servo tick counter (0 at the first tick)
    ("t_ns", _I8),                      # the tick's time
    ("l_m", _F8, _LEGS),                # measured leg lengths
    ("l_dot_mps", _F8, _LEGS),          # estimated leg rates
    ("u_n", _F8, _LEGS),                # forces commanded (after the limit)
    ("s_mps", _F8, _LEGS),              # sliding function s = e_dot + lambda e, eq. (8)
    ("e_m", _F8, _LEGS),                # tracking error e = l - l_d
    ("state", _I4),                     # supervisor state
    ("faults", _U8),                    # latched fault word
])

# The servo's and supervisor's own status of one tick, beside its SERVO_FEEDBACK (which holds
# the tick, its time, the state and the faults): timing and what the tick worked from.
SERVO_STATUS = _record([
    ("lateness_ns", _I8),               # wake-up minus the tick's deadline (wall clock)
    ("exec_ns", _I8),                   # read -> write time of the tick
    ("overruns", _I8),                  # ticks so far whose work missed the next deadline
    ("board_status", _I8),              # hal.Status of the tick's read | write
    ("model_tick", _I8),                # tick of the dynamics model used (-1: the start model)
    ("model_age_ticks", _I8),           # tick - model_tick
    ("setpoint_tick", _I8),             # tick of the setpoint used (-1: none, holding)
    ("fifo_level", _I4),                # setpoints waiting in the FIFO after this tick
    ("host_paused_ns", _I8),            # of the lateness: a host pause (dsp_node._loop)
])

# One tick of telemetry, DSP -> PC through the telemetry ring (and on to zenoh, traces).
TELEMETRY = _record([
    ("feedback", SERVO_FEEDBACK),       # tick, time, l, l_dot, u, s, e, state, faults
    ("status", SERVO_STATUS),           # timing, model age, FIFO level
    ("setpoint", SETPOINT),             # the setpoint the law tracked this tick
    ("u_request_n", _F8, _LEGS),        # the law's forces before the force limit
    ("true_l_m", _F8, _LEGS),           # the plant's true leg lengths (simulated board only)
    ("true_pose_m_rad", _F8, _LEGS),    # the plant's true pose (simulated board only)
    ("truth_valid", np.uint8),          # 1: the two above come from the board's truth
])

RECORDS: dict[str, np.dtype] = {
    "board_feedback": BOARD_FEEDBACK, "board_command": BOARD_COMMAND, "setpoint": SETPOINT,
    "dynamics": DYNAMICS, "servo_feedback": SERVO_FEEDBACK, "servo_status": SERVO_STATUS,
    "telemetry": TELEMETRY,
}


def new_record(dtype: np.dtype) -> np.ndarray:
    """One zeroed record of ``dtype`` (a 0-d structured array; ``rec["l_m"]`` is a view)."""
    return np.zeros((), dtype)


def field_offset(dtype: np.dtype, *path: str) -> int:
    """Byte offset of the (nested) field ``path`` in a record of ``dtype``:
    ``field_offset(TELEMETRY, "feedback", "l_m")``."""
    off = 0
    for name in path:
        sub, at = dtype.fields[name][:2]
        off, dtype = off + at, sub
    return off


def field_word(dtype: np.dtype, *path: str) -> int:
    """The offset of an 8-byte field (or an array of them) in int64 words: its index in
    ``record_words`` of a record."""
    off = field_offset(dtype, *path)
    if off % 8:
        raise ValueError(f"record field {'.'.join(path)}: found byte offset {off}, expected "
                         "a multiple of 8")
    return off // 8


def record_words(rec: np.ndarray) -> np.ndarray:
    """The bytes of one record (a 0-d structured array; every layout here is a whole number
    of words) as an int64 array (n,) sharing its memory: compiled code and hot paths read
    and write fields there by ``field_word`` index, without a field lookup."""
    return rec.reshape(1).view(np.int64)


class _ArrayField:
    """An array field: reading gives the view into the record; assigning writes in place."""

    __slots__ = ("index",)

    def __init__(self, index: int):
        self.index = index

    def __get__(self, obj, owner=None):
        return self if obj is None else obj._views[self.index]

    def __set__(self, obj, value) -> None:
        obj._views[self.index][...] = value


class _ScalarField(_ArrayField):
    """A scalar field: reads as a Python int, float or bool; assigning writes the record."""

    __slots__ = ()

    def __get__(self, obj, owner=None):
        return self if obj is None else obj._views[self.index].item()

    def __set__(self, obj, value) -> None:
        obj._views[self.index][()] = value


class RecordView:
    """Attribute access to one record, in place: the record is the data, this is its face.

    A subclass sets ``DTYPE``; every field becomes an attribute. Array fields are numpy views
    into the record (write them in place, or assign: ``fb.leg_length_m = l`` copies into the
    record); scalar fields read as Python numbers and assign into the record. ``record`` is
    the 0-d structured array itself, to copy into a FIFO slot, a mailbox or a trace row
    (``trace[k] = view.record``). Building a view allocates; using one does not.
    """

    DTYPE: ClassVar[np.dtype]
    __slots__ = ("record", "_views")

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        for i, name in enumerate(cls.DTYPE.names):
            shape = cls.DTYPE.fields[name][0].shape
            setattr(cls, name, _ArrayField(i) if shape else _ScalarField(i))

    def __init__(self, record: np.ndarray | None = None):
        if record is None:
            record = new_record(self.DTYPE)
        elif not (isinstance(record, np.ndarray) and record.dtype == self.DTYPE
                  and record.shape == ()):
            found = f"{getattr(record, 'dtype', type(record).__name__)} of shape " \
                    f"{getattr(record, 'shape', '?')}"
            raise TypeError(f"{type(self).__name__} record: found {found}, expected one "
                            f"record (shape ()) of its dtype")
        self.record = record
        self._views = tuple(record[name] for name in self.DTYPE.names)

    def __repr__(self) -> str:
        fields = ", ".join(f"{n}={getattr(self, n)!r}" for n in self.DTYPE.names)
        return f"{type(self).__name__}({fields})"
