"""The hardware abstraction layer: the DSP's board behind one contract.

Two levels, as LinuxCNC's hostmot2: a register-level ``RawPort`` (counters, DAC and ADC
codes, enables, watchdog) that each backend implements, and the device logic in ``Board``
(encoder unwrap, zero offsets, force/volt/code and code/volt/ampere scaling, fault word),
written once above it. Backends are chosen by name (``[hal] board``) through the registry;
``sim`` (hal.sim) is the built-in simulated board driving a MuJoCo plant.

    board = create_board(config, timing="realtime")   # UNCONFIGURED ("lockstep": harness)
    board.configure(t_ns)              # INACTIVE: feedback valid, outputs 0 V
    board.activate()                   # ACTIVE
    fb = board.read(t_ns, period_ns)   # every cycle
    board.write(t_ns, period_ns, cmd)  # every cycle
    board.close()

Imports: ``shared`` only; numba (the device logic's kernels, hal._kernels) when a ``Board``
is built (or the loopback board's simulated hardware opened), not at ``import hal``.
"""

from hal._board import Board
from hal._port import (
    ADC_BITS,
    CODE_MAX,
    CODE_MIN,
    COUNTER_BITS,
    DAC_BITS,
    FULL_SCALE_V,
    N_ADC,
    N_COUNTERS,
    N_DAC,
    N_LEGS,
    TIMER_BITS,
    TIMINGS,
    VOLTS_PER_CODE,
    WATCHDOG_BITTEN,
    RawInputs,
    RawPort,
    code_to_volts,
    codes_to_volts_into,
    volts_to_code,
    volts_to_codes_into,
)
from hal._registry import (
    BUILTIN_BOARDS,
    ENTRY_POINT_GROUP,
    available_boards,
    create_board,
    load_port_class,
)
from hal._scaling import CurrentAdc, EncoderUnwrap, ForceDac, VoltsDac
from hal._types import STICKY, BoardState, Command, Feedback, Status
from hal._watchdog import BoardTimer, SoftwareWatchdog
from shared.errors import OperationError, StartupError  # what a driver raises

__all__ = [
    "ADC_BITS", "BUILTIN_BOARDS", "CODE_MAX", "CODE_MIN", "COUNTER_BITS", "DAC_BITS",
    "ENTRY_POINT_GROUP",
    "FULL_SCALE_V", "N_ADC", "N_COUNTERS", "N_DAC", "N_LEGS", "STICKY", "TIMER_BITS", "TIMINGS",
    "VOLTS_PER_CODE", "WATCHDOG_BITTEN", "Board", "BoardState", "Command", "CurrentAdc",
    "EncoderUnwrap",
    "Feedback", "ForceDac", "OperationError", "RawInputs", "RawPort", "StartupError", "Status",
    "VoltsDac", "available_boards",
    "create_board", "load_port_class",
    "BoardTimer", "SoftwareWatchdog", "code_to_volts", "codes_to_volts_into", "volts_to_code",
    "volts_to_codes_into",
]
