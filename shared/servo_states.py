"""The DSP supervisor's states and fault word, as both processes read them.

The DSP writes its state and latched fault word into its side of the dual-port RAM
(``Dpram.set_state`` / ``set_faults``) and into every telemetry record
(``SERVO_FEEDBACK.state`` / ``.faults``); the PC, the monitor and the report read them. The
transitions and what causes each fault are the supervisor's (``dsp_node``); what the values
mean is declared here, once.
"""

from __future__ import annotations

import enum


class ServoState(enum.IntEnum):
    """Where the servo is. Amplifiers are on only in ARMED, RUNNING, HOLD and STOPPING.

    BOOT: starting (board, dual-port RAM, warm-up); no tick served yet.
    IDLE: ticks served, feedback and telemetry published, amplifiers off (brakes hold).
    ARMED: amplifiers on, holding the position where it was armed (zero desired velocity).
    RUNNING: tracking the setpoint FIFO.
    HOLD: holding the last commanded position with zero desired velocity (never a jump).
    STOPPING: a controlled stop: at rest, then amplifiers off, then IDLE.
    FAULT: amplifiers off at once; stays until the faults are reset (from IDLE's side).
    """

    BOOT = 0
    IDLE = 1
    ARMED = 2
    RUNNING = 3
    HOLD = 4
    STOPPING = 5
    FAULT = 6


class Fault(enum.IntFlag):
    """Causes, latched in the fault word until reset; several may be set at once."""

    BOARD_IO = 1 << 0           # the board's port failed a read or write
    BOARD_WATCHDOG = 1 << 1     # the board's DAC watchdog bit
    AMPLIFIER = 1 << 2          # an amplifier reported a fault
    ENCODER = 1 << 3            # a counter moved implausibly (jump, cable)
    STROKE_LIMIT = 1 << 4       # a leg beyond the soft stroke limits
    SATURATION = 1 << 5         # the law asked for more than the peak force for too long
    MODEL_STALE = 1 << 6        # the dynamics model is older than its warning age (kept)
    MODEL_TOO_OLD = 1 << 7      # ... older than its limit: HOLD
    FIFO_UNDERFLOW = 1 << 8     # no setpoint for this tick while RUNNING: HOLD
    PC_LOST = 1 << 9            # the PC's heartbeat stopped: HOLD, then a controlled stop
    EMERGENCY_STOP = 1 << 10    # commanded: amplifiers off now
    OVERRUN = 1 << 11           # ticks missed beyond the overrun policy's allowance
    INTERNAL = 1 << 12          # the tick caught an error of its own (a bug): FAULT
    # Motion supervision (what only shows in the motion, not in the board's status):
    FOLLOWING_ERROR = 1 << 13   # a leg's |e| beyond its speed-scaled following-error limit
    DAC_READBACK = 1 << 14      # the board's DAC readback differs from the command
    FORCE_NO_MOTION = 1 << 15   # a leg's force at the limit while its error grows
    ENCODER_FROZEN = 1 << 16    # a counter stands still while its setpoint moves
    PEER_CORRUPT = 1 << 17      # a word of the PC's side of the segment is out of range

    @classmethod
    def board(cls) -> int:
        """The faults that come from the board's status word: FAULT, amplifiers off."""
        return int(cls.BOARD_IO | cls.BOARD_WATCHDOG | cls.AMPLIFIER | cls.ENCODER)

    @classmethod
    def warnings(cls) -> int:
        """The bits that are warnings, not faults: latched and reported, but they neither
        stop nor hold the servo (summaries list them apart from the faults)."""
        return int(cls.MODEL_STALE | cls.OVERRUN)


def state_name(value: int) -> str:
    """The servo state's name, or ``state N`` when ``value`` is none of ours (for messages,
    the dashboard and reports)."""
    try:
        return ServoState(int(value)).name
    except ValueError:
        return f"state {int(value)}"


def pc_model_rows(telemetry):
    """The TELEMETRY rows (a mask, (n,)) whose model age counts: RUNNING with a model of the
    PC's (not the start model, ``model_tick`` -1). For the PC's and the report's figures."""
    running = telemetry["feedback"]["state"] == ServoState.RUNNING
    return running & (telemetry["status"]["model_tick"] >= 0)


def fault_names(word: int) -> list[str]:
    """The names of the faults set in ``word``, lowest bit first (for messages and reports)."""
    return [f.name for f in Fault if word & f]


def split_names(word: int) -> tuple[list[str], list[str]]:
    """(the faults, the warnings) set in ``word`` by name (Fault.warnings() tells them
    apart), for summaries that keep warnings apart from faults."""
    warn = Fault.warnings()
    return fault_names(word & ~warn), fault_names(word & warn)
