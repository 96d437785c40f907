"""What crosses the board contract each cycle: the lifecycle states, the command, the
feedback and the status word."""

from __future__ import annotations

import enum

import numpy as np

from hal._port import N_ADC, N_DAC, N_LEGS


class BoardState(enum.Enum):
    """Lifecycle of a board (ros2_control's hardware-component states, simplified).

    UNCONFIGURED: constructed, nothing touched; no read or write.
    INACTIVE: connected and referenced; ``read`` gives valid feedback; ``write`` drives
        0 V on every DAC with the amplifiers disabled, whatever is commanded (it still
        refreshes the watchdog). Faults are reset here.
    ACTIVE: ``write`` drives the commanded forces; amplifiers follow ``Command.enable``.
    CLOSED: outputs at 0 V, amplifiers disabled, the port released; final.
    """

    UNCONFIGURED = "unconfigured"
    INACTIVE = "inactive"
    ACTIVE = "active"
    CLOSED = "closed"


class Status(enum.IntFlag):
    """Status word of read/write. The sticky faults (``STICKY``) stay set until
    ``Board.reset_faults``; the others describe one call."""

    IO_ERROR = 1 << 0        # sticky: the port failed a read or a write
    WATCHDOG = 1 << 1        # sticky: the board's DAC watchdog fired
    AMPLIFIER = 1 << 2       # sticky: an amplifier reported a fault (see amp_fault_mask)
    ENCODER = 1 << 3         # sticky: a counter moved implausibly fast (see encoder_fault_mask)
    SATURATED = 1 << 8       # this write: a force beyond the peak force was clipped to it
    BAD_COMMAND = 1 << 9     # this write: a non-finite force or spare voltage, sent as 0
    NOT_ACTIVE = 1 << 10     # this write: the board is not ACTIVE, outputs forced to 0 V
    NOT_READY = 1 << 11      # this call: unconfigured or closed; nothing was done

    @classmethod
    def sticky(cls) -> int:
        return int(cls.IO_ERROR | cls.WATCHDOG | cls.AMPLIFIER | cls.ENCODER)


STICKY = Status.sticky()


class Command:
    """One cycle's command, preallocated: fill the arrays in place.

    force_n (6,): leg forces, N (clipped at the amplifiers' peak force); enable: amplifiers
    on; aux_v (2,): the spare DAC channels 6..7, V.
    """

    __slots__ = ("force_n", "enable", "aux_v")

    def __init__(self) -> None:
        self.force_n = np.zeros(N_LEGS)
        self.enable = False
        self.aux_v = np.zeros(N_DAC - N_LEGS)


class Feedback:
    """One cycle's feedback, preallocated and overwritten by every ``read`` (copy to keep).

    t_ns, period_ns: the read's time and period; leg_length_m (6,): joint-to-joint leg
    lengths, m; counts (6,) int64: unwrapped counter values; raw_counts (6,) int64: 24-bit;
    adc_v (16,): ADC inputs, V; motor_current_a (6,): current monitors 0..5, A;
    dac_v (8,): the DAC outputs as they are (readback), V; timer_ticks: 18-bit board timer;
    amp_enabled, amp_fault_mask, encoder_fault_mask: bit i for leg i+1; status: Status bits.
    """

    __slots__ = ("t_ns", "period_ns", "leg_length_m", "counts", "raw_counts", "adc_v",
                 "motor_current_a", "dac_v", "timer_ticks", "amp_enabled", "amp_fault_mask",
                 "encoder_fault_mask", "status")

    def __init__(self) -> None:
        self.t_ns = 0
        self.period_ns = 0
        self.leg_length_m = np.zeros(N_LEGS)
        self.counts = np.zeros(N_LEGS, dtype=np.int64)
        self.raw_counts = np.zeros(N_LEGS, dtype=np.int64)
        self.adc_v = np.zeros(N_ADC)
        self.motor_current_a = np.zeros(N_LEGS)
        self.dac_v = np.zeros(N_DAC)
        self.timer_ticks = 0
        self.amp_enabled = 0
        self.amp_fault_mask = 0
        self.encoder_fault_mask = 0
        self.status = 0
