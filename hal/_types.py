"""What crosses the board contract each cycle: the lifecycle states, the command, the
feedback and the status word."""

from __future__ import annotations

import enum

from shared.records import BOARD_COMMAND, BOARD_FEEDBACK, RecordView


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


class Command(RecordView):
    """One cycle's command: a view on a ``shared.records.BOARD_COMMAND`` record; fill it in
    place each cycle.

    force_n (6,): leg forces, N (clipped at the amplifiers' peak force); enable: amplifiers
    on; aux_v (2,): the spare DAC channels 6..7, V.
    """

    DTYPE = BOARD_COMMAND
    __slots__ = ()


class Feedback(RecordView):
    """One cycle's feedback: a view on a ``shared.records.BOARD_FEEDBACK`` record, overwritten
    by every ``read`` (copy ``feedback.record`` to keep it).

    t_ns, period_ns: the read's time and period; leg_length_m (6,): joint-to-joint leg
    lengths, m; counts (6,) int64: unwrapped counter values; raw_counts (6,) int64: 24-bit;
    adc_v (16,): ADC inputs, V; motor_current_a (6,): current monitors 0..5, A;
    dac_v (8,): the DAC outputs as they are (readback), V; timer_ticks: 18-bit board timer;
    amp_enabled, amp_fault_mask, encoder_fault_mask: bit i for leg i+1; status: Status bits.
    """

    DTYPE = BOARD_FEEDBACK
    __slots__ = ()
