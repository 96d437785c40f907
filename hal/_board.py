"""The board contract: lifecycle plus one read and one write per servo cycle, as device
logic (unwrap, zero offsets, scaling, fault word) over any register-level RawPort.

Lifecycle (meanings in BoardState): UNCONFIGURED --configure--> INACTIVE --activate-->
ACTIVE --deactivate--> INACTIVE; close() from any state -> CLOSED. Lifecycle calls are not
real time and raise (StartupError, OperationError); ``read`` and ``write`` never raise:
they return the status word and latch sticky faults (ros2_control's read/write rule).
"""

from __future__ import annotations

import numpy as np

from hal._port import ALL_LEGS, N_DAC, N_LEGS, RawInputs, RawPort, code_to_volts
from hal._scaling import CurrentAdc, EncoderUnwrap, ForceDac, _kernels
from hal._types import BoardState, Command, Feedback, Status
from shared.errors import OperationError, SpmError, StartupError
from shared.geometry import leg_lengths
from shared.records import BOARD_FEEDBACK, field_word, record_words


class Board:
    """A board as the DSP sees it: forces out, leg lengths and currents in.

    ``port``: the backend's RawPort; ``config``: the resolved Config (nominal actuator for
    counts per metre and peak force, ``[hal.*]`` for scaling, watchdog, homing).

    ``truth_l_m`` (6,), ``truth_pose_m_rad`` (6,), ``truth_valid``: the machine's true leg
    lengths and pose at the instant of the last ``read``, where the port offers them
    (``RawPort.truth_into``: the simulated board does); ``truth_valid`` False otherwise.

    ``port_failures``: how many ``read_inputs``/``write_outputs`` calls failed (returned
    False or raised) since the board was created; ``last_port_error``: the exception the
    last raising call raised (None: none raised), or the device logic raised on the inputs the
    port handed over (an array of another type, a status beyond 64 bits; an array of another
    size is IO_ERROR without one), kept so that a driver's author sees their own error behind
    ``Status.IO_ERROR`` (the conformance suite shows it).
    """

    def __init__(self, port: RawPort, config):
        self.port = port
        self.config = config
        self.state = BoardState.UNCONFIGURED
        act = config.machine.actuator
        self.unwrap = EncoderUnwrap(N_LEGS, act.metres_per_count)
        self.dac = ForceDac(config.hal.scaling.force_per_volt_n_per_v, act.force_peak_n)
        self.adc = CurrentAdc(config.hal.scaling.current_per_volt_a_per_v)
        self._dac_params = self.dac.params
        self.feedback = fb = Feedback()
        self.faults = 0              # sticky Status bits
        self.dac_codes = np.zeros(N_DAC, dtype=np.int64)   # as last written
        self._zero_codes = np.zeros(N_DAC, dtype=np.int64)
        self._raw = RawInputs()
        # The device logic is two compiled calls (hal._kernels) writing the feedback record
        # through its word views, int64 and float64 over the same bytes.
        k = _kernels()
        self._k_read, self._k_write = k.board_read, k.board_write
        self._fb_words = record_words(fb.record)
        # board_read's state (hal._kernels.S_*): the last read to check against, the unwrap's
        # scratch, and its parameters (R_*): metres per count, the counts per ns a leg may
        # move between two reads (plus 2 of quantisation), A per V.
        self._read_state = np.zeros(k.N_READ_STATE, np.int64)
        self._read_state.view(np.float64)[k.S_PARAMS:] = [
            act.metres_per_count,
            config.hal.encoder.max_speed_mps / act.metres_per_count * 1e-9,
            self.adc.amps_per_volt]
        # A port without truth_into of its own (real hardware) is not asked every read.
        self._truth = type(port).truth_into is not RawPort.truth_into
        self._cmd: Command | None = None                  # the last command written, and
        self._cmd_floats = np.zeros(N_DAC)                # its force and spare-volt words
        self.truth_l_m = np.zeros(N_LEGS)
        self.truth_pose_m_rad = np.zeros(N_LEGS)
        self.truth_valid = False
        self.port_failures = 0
        self.last_port_error: BaseException | None = None

    # ---- lifecycle (not real time) -------------------------------------------------------
    def configure(self, t_ns: int = 0) -> None:
        """Open the port, take the first reading, check that the outputs are at rest, set the
        zero offsets from the reference pose ``[hal.homing] reference_pose``.
        UNCONFIGURED -> INACTIVE. Raises StartupError naming the backend; after a failure
        past ``open`` the port is closed again and the board stays UNCONFIGURED."""
        self._require(BoardState.UNCONFIGURED, "configure")
        name = self.port.name
        try:
            self.port.open(t_ns)
        except SpmError:
            raise
        except Exception as exc:  # a driver's own exception: say which board failed
            raise StartupError(f"board {name!r}: open failed: {exc}") from exc
        try:
            self._first_reading(t_ns)
        except BaseException as exc:
            self._release_after_failure(exc)
            if isinstance(exc, SpmError) or not isinstance(exc, Exception):
                raise
            raise StartupError(f"board {name!r}: configure failed after open: "
                               f"{type(exc).__name__}: {exc}") from exc
        # No write here: open() left the outputs at 0 V, and a write would arm the watchdog
        # before the servo loop runs (it would bite while the process is still starting).
        self._read_state[_kernels().S_CHECKED] = 0
        self.state = BoardState.INACTIVE

    def _first_reading(self, t_ns: int) -> None:
        name, raw = self.port.name, self._raw
        try:
            ok = self.port.read_inputs(t_ns, raw)
        except Exception as exc:
            raise StartupError(f"board {name!r}: the first read raised "
                               f"{type(exc).__name__}: {exc}") from exc
        if not ok:
            why = "the port reports an I/O error" if self.port.io_error else \
                "read_inputs returned False without setting io_error"
            raise StartupError(f"board {name!r}: the first read failed ({why})")
        # INACTIVE means no command reaches the motors: check it on the pins, not on trust.
        if raw.dac_readback_codes.any() or raw.amp_enabled:
            volts = ", ".join(f"{v:.3g}" for v in code_to_volts(raw.dac_readback_codes))
            raise StartupError(
                f"board {name!r}: after open the outputs are not at rest: DAC readback "
                f"[{volts}] V, amplifier enables 0b{raw.amp_enabled:06b}; expected 0 V on "
                "every DAC and no enable (open() must drive them so)")
        self.unwrap.start(raw.counters)
        reference = leg_lengths(self.config.machine.geometry,
                                self.config.hal.homing.reference_pose)
        self.unwrap.set_position(reference)

    def _release_after_failure(self, exc: BaseException) -> None:
        try:
            self.port.close()
        except Exception as close_exc:   # keep the first failure; mention the second
            exc.add_note(f"closing board {self.port.name!r} afterwards failed too: "
                         f"{type(close_exc).__name__}: {close_exc}")

    def activate(self) -> None:
        """INACTIVE -> ACTIVE: from the next write, commands reach the amplifiers."""
        self._require(BoardState.INACTIVE, "activate")
        self.port.on_activate()
        self.state = BoardState.ACTIVE

    def deactivate(self, t_ns: int) -> None:
        """ACTIVE -> INACTIVE: 0 V on every DAC, amplifiers disabled, now."""
        self._require(BoardState.ACTIVE, "deactivate")
        self.state = BoardState.INACTIVE
        self.port.write_outputs(t_ns, 0, self._zero_codes, 0)

    def close(self) -> None:
        """Any state -> CLOSED: outputs at 0 V, amplifiers off, port released. Idempotent."""
        if self.state is BoardState.CLOSED:
            return
        was_open = self.state is not BoardState.UNCONFIGURED
        self.state = BoardState.CLOSED
        if was_open:
            self.port.close()

    def home(self, leg_length_m: np.ndarray) -> None:
        """Set the zero offsets so that the present counts mean ``leg_length_m`` (6,), m
        (after a homing run, or at a known pose). Uses the latest read; INACTIVE only."""
        self._require(BoardState.INACTIVE, "home")
        self.unwrap.set_position(leg_length_m)

    def preset_counters(self, t_ns: int, counts: np.ndarray) -> None:
        """Load the six hardware counters with ``counts`` (6,), 0..2^24-1, keeping the leg
        lengths (the zero offsets follow), through the port's optional
        ``RawPort.preset_counters``. INACTIVE only. Raises NotImplementedError for a board
        that cannot preset its counters, OperationError if the read after it fails."""
        self._require(BoardState.INACTIVE, "preset_counters")
        lengths = self.unwrap.position_into(np.zeros(N_LEGS))
        self.port.preset_counters(t_ns, np.asarray(counts, dtype=np.int64))
        raw = self._raw
        if not self.port.read_inputs(t_ns, raw):
            raise OperationError(f"board {self.port.name!r}: the read after "
                                 "preset_counters failed")
        self.unwrap.start(raw.counters)      # a jump that is no motion: not unwrapped
        self.unwrap.set_position(lengths)
        self._read_state[_kernels().S_CHECKED] = 0

    def reset_faults(self, t_ns: int) -> None:
        """Clear the sticky faults and re-arm the board (watchdog, amplifier latches).
        INACTIVE only, so that nothing moves when the outputs come back."""
        self._require(BoardState.INACTIVE, "reset_faults")
        self.port.reset(t_ns)
        self.faults = 0
        self.feedback.encoder_fault_mask = 0

    # ---- the servo cycle (real time: never raises) ---------------------------------------
    def read(self, t_ns: int, period_ns: int) -> Feedback:
        """Latch the inputs: leg lengths, currents, DAC readback, status. Returns the
        board's one Feedback object, overwritten by the next read."""
        fb = self.feedback
        state = self.state
        if state is _UNCONFIGURED or state is _CLOSED:
            self._stamp(t_ns, period_ns, int(Status.NOT_READY) | self.faults)
            return fb
        raw = self._raw
        try:
            ok = self.port.read_inputs(t_ns, raw)
        except Exception as exc:   # a driver bug must not kill the servo loop: latch it
            self.last_port_error = exc     # kept, not formatted: nothing else allocated
            ok = False
        if not ok:
            self.port_failures += 1
            self.faults |= _IO_ERROR
            self._stamp(t_ns, period_ns, self.faults)
            self.truth_valid = False
            return fb
        faults = self.faults | _IO_ERROR if self.port.io_error else self.faults
        unwrap = self.unwrap
        try:
            self.faults = self._k_read(
                raw.counters, raw.adc_codes, raw.dac_readback_codes, raw.timer_ticks,
                raw.status, raw.amp_enabled, faults, t_ns, period_ns, self._read_state,
                unwrap.counts, unwrap.zero, self._fb_words)
        except Exception as exc:   # inputs of another type or out of range: a driver bug
            self.last_port_error = exc
            self.faults = faults | _IO_ERROR
            self._stamp(t_ns, period_ns, self.faults)
            self.truth_valid = False
            return fb
        if self._truth:
            try:
                self.truth_valid = bool(self.port.truth_into(self.truth_l_m,
                                                             self.truth_pose_m_rad))
            except Exception:          # optional and for telemetry only: never the servo's end
                self.truth_valid = False
        return fb

    def write(self, t_ns: int, period_ns: int, command: Command) -> int:
        """Drive the command for the coming period; returns the Status word of this call.

        Forces are clipped at the peak force (SATURATED) and quantised to 12 bits; a
        non-finite force or spare voltage is sent as 0 (BAD_COMMAND); spare voltages are
        clipped to +-10 V like the converter. Outside ACTIVE every DAC gets 0 V and the
        amplifiers are disabled (NOT_ACTIVE).
        """
        state = self.state
        if state is _UNCONFIGURED or state is _CLOSED:
            return int(Status.NOT_READY) | self.faults
        codes = self.dac_codes
        if state is _ACTIVE:
            if command is not self._cmd:     # another Command: bind its record's words once
                self._cmd = command
                self._cmd_floats = record_words(command.record).view(np.float64)
            status = self._k_write(self._cmd_floats, codes, self._dac_params)
            enable = ALL_LEGS if command.enable else 0
        else:
            codes[:] = 0
            enable = 0
            status = _NOT_ACTIVE
        try:
            ok = self.port.write_outputs(t_ns, period_ns, codes, enable)
        except Exception as exc:
            self.last_port_error = exc
            ok = False
        if not ok:
            self.port_failures += 1
        if not ok or self.port.io_error:
            self.faults |= _IO_ERROR
        return status | self.faults

    # ---- helpers -----------------------------------------------------------------------
    def _stamp(self, t_ns: int, period_ns: int, status: int) -> None:
        """A read that did not reach the device logic: its time, period and status words
        (the kernel writes them itself on the common path)."""
        words = self._fb_words
        words[_W_T] = t_ns
        words[_W_PERIOD] = period_ns
        words[_W_STATUS] = status

    def _require(self, state: BoardState, action: str) -> None:
        if self.state is not state:
            exc = StartupError if action == "configure" else OperationError
            raise exc(f"board {self.port.name!r}: cannot {action} in state "
                      f"{self.state.value}, expected {state.value}")

    def __enter__(self) -> "Board":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


# Module constants on the hot path (an Enum member looked up on its class costs ~75 ns).
_UNCONFIGURED, _CLOSED, _ACTIVE = BoardState.UNCONFIGURED, BoardState.CLOSED, BoardState.ACTIVE
# Plain ints on the hot path (IntFlag arithmetic costs a microsecond a go).
_IO_ERROR, _NOT_ACTIVE = int(Status.IO_ERROR), int(Status.NOT_ACTIVE)
_W_T, _W_PERIOD, _W_STATUS = (field_word(BOARD_FEEDBACK, f) for f in ("t_ns", "period_ns",
                                                                       "status"))
