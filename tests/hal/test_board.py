"""The device logic's promises that do not depend on a backend: read and write never raise."""

from __future__ import annotations

import numpy as np
import pytest

from hal import Board, BoardState, Command, Status
from hal.loopback import LoopbackPort
from shared.config import load_config
from shared.errors import ConfigError, StartupError
from shared.kinematics import Kinematics


class FlakyPort(LoopbackPort):
    """A driver with a bug: raises from its hot path on demand."""
    fail = False

    def read_inputs(self, t_ns, inputs):
        if self.fail:
            raise RuntimeError("driver bug")
        return super().read_inputs(t_ns, inputs)

    def write_outputs(self, t_ns, period_ns, dac_codes, amp_enable):
        if self.fail:
            raise OSError("bus error")
        return super().write_outputs(t_ns, period_ns, dac_codes, amp_enable)


def test_port_exceptions_latch_io_error_instead_of_raising():
    config = load_config()
    board = Board(FlakyPort(config), config)
    board.configure(0)
    board.activate()
    board.port.fail = True
    fb = board.read(0, 1_000_000)
    assert fb.status & Status.IO_ERROR
    assert board.write(0, 1_000_000, Command()) & Status.IO_ERROR
    board.port.fail = False
    assert board.read(1_000_000, 1_000_000).status & Status.IO_ERROR      # sticky
    board.deactivate(0)
    board.reset_faults(0)
    assert board.read(2_000_000, 1_000_000).status & Status.IO_ERROR == 0
    board.close()


def test_read_and_write_before_configure_and_after_close():
    config = load_config(None, ["hal.board=loopback"])
    board = Board(LoopbackPort(config), config)
    assert board.read(0, 1).status == Status.NOT_READY
    board.configure(0)
    board.close()
    cmd = Command()
    cmd.force_n[:] = np.nan
    assert board.write(0, 1, cmd) == Status.NOT_READY


def _active_loopback():
    config = load_config(None, ["hal.board=loopback"])
    board = Board(LoopbackPort(config), config)
    board.configure(0)
    board.activate()
    return board


def test_non_finite_spare_volts_are_zero_and_flagged():
    board = _active_loopback()
    cmd = Command()
    for aux, volts in (([np.inf, -np.inf], [0.0, 0.0]), ([np.nan, 1.0], [0.0, 1.0])):
        cmd.aux_v[:] = aux
        assert board.write(0, 1_000_000, cmd) & Status.BAD_COMMAND
        assert board.read(0, 1_000_000).dac_v[6:] == pytest.approx(volts, abs=0.005)
    cmd.aux_v[:] = [12.0, -12.0]                    # finite: clipped to the rails, no flag
    assert board.write(0, 1_000_000, cmd) & Status.BAD_COMMAND == 0
    board.close()


def test_saturated_and_bad_command_are_reported_together():
    board = _active_loopback()
    cmd = Command()
    cmd.force_n[:] = [np.nan, 5000.0, 0, 0, 0, 0]   # NaN on one leg, 5 kN on another
    status = board.write(0, 1_000_000, cmd)
    assert status & Status.BAD_COMMAND and status & Status.SATURATED
    board.close()


class FirstReadFails(LoopbackPort):
    """Opens, then cannot read; counts its closes."""
    def __init__(self, config):
        super().__init__(config)
        self.closes = 0
        self.read_error = None

    def read_inputs(self, t_ns, inputs):
        if self.read_error is not None:
            raise self.read_error
        self.io_error = True
        return False

    def close(self):
        self.closes += 1
        super().close()


class OpenKeepsOutputs(LoopbackPort):
    """open() leaves stale outputs of a previous session on the pins."""
    def open(self, t_ns):
        super().open(t_ns)
        self._dac[:2] = [1000, -500]
        self._enable = 0b000011


def test_a_failed_first_read_closes_the_port_and_says_why():
    config = load_config(None, ["hal.board=loopback"])
    port = FirstReadFails(config)
    board = Board(port, config)
    with pytest.raises(StartupError, match=r"board 'loopback': the first read failed "
                                           r"\(the port reports an I/O error\)"):
        board.configure(0)
    assert port.closes == 1 and not port._open
    assert board.state is BoardState.UNCONFIGURED        # may be configured again
    port.read_error = RuntimeError("bus hung")
    with pytest.raises(StartupError, match="first read raised RuntimeError: bus hung"):
        board.configure(0)
    assert port.closes == 2
    board.close()
    assert port.closes == 2 and board.state is BoardState.CLOSED


def test_configure_refuses_outputs_that_are_not_at_rest():
    config = load_config(None, ["hal.board=loopback"])
    port = OpenKeepsOutputs(config)
    port.name = "stale"
    board = Board(port, config)
    with pytest.raises(StartupError) as info:
        board.configure(0)
    text = str(info.value)
    assert "board 'stale'" in text and "not at rest" in text
    assert "4.88" in text and "-2.44" in text and "0b000011" in text     # what was found
    assert not port._open and board.state is BoardState.UNCONFIGURED


def test_a_reference_pose_outside_the_stroke_is_a_config_error():
    with pytest.raises(ConfigError) as info:
        load_config(None, ["hal.homing.reference_pose=[0, 0, 5, 0, 0, 0]"])
    (problem,) = info.value.problems
    assert problem.key == "hal.homing.reference_pose"
    assert "leg 1 5.556 m" in problem.found and "0.51..0.71 m" in problem.expected
    tilted = "[0.01, 0, 0.03, 0, 0.05, 0]"              # within the stroke: accepted
    accepted = load_config(None, [f"hal.homing.reference_pose={tilted}"])
    assert accepted.hal.homing.reference_pose.tolist() == [0.01, 0, 0.03, 0, 0.05, 0]


def test_the_config_check_uses_the_same_leg_lengths_as_the_kinematics():
    geometry = load_config().geometry
    rng = np.random.default_rng(3)
    for pose in rng.uniform([-.1, -.1, -.1, -.3, -.3, -.5], [.1, .1, .1, .3, .3, .5], (20, 6)):
        assert np.allclose(geometry.leg_lengths_m(pose),
                           Kinematics(geometry).leg_lengths(pose), atol=1e-12)


class BadInputsPort(LoopbackPort):
    """A driver with a bug in what it hands over: inputs of the wrong size or type."""
    bug = None

    def read_inputs(self, t_ns, inputs):
        ok = super().read_inputs(t_ns, inputs)
        if self.bug == "size":
            inputs.counters = inputs.counters[:5]
        elif self.bug == "type":
            inputs.counters = inputs.counters.astype(float)
        elif self.bug == "range":
            inputs.status = 1 << 70
        return ok


@pytest.mark.parametrize("bug", ["size", "type", "range"])
def test_inputs_the_device_logic_cannot_take_latch_io_error_instead_of_raising(bug):
    """The compiled device logic given a (6,) array of another size, a float array or a
    status word beyond 64 bits: read returns IO_ERROR (sticky), the leg lengths untouched."""
    config = load_config(None, ["hal.board=loopback"])
    board = Board(BadInputsPort(config), config)
    board.configure(0)
    fb = board.read(0, 1_000_000)
    assert fb.status == 0
    lengths = fb.leg_length_m.copy()
    board.port.bug = bug
    fb = board.read(1_000_000, 1_000_000)
    assert fb.status & Status.IO_ERROR
    assert fb.leg_length_m.tolist() == lengths.tolist()
    assert board.port_failures == 0                   # the port's calls did not fail
    assert (board.last_port_error is None) == (bug == "size")     # a size is no exception
    board.port.bug = None
    assert board.read(2_000_000, 1_000_000).status & Status.IO_ERROR     # sticky
    board.close()


def test_read_and_write_compile_nothing_whatever_they_are_given():
    """The device logic is compiled when a Board is built (eager signatures): a read, and
    writes with clipped, non-finite and spare-channel commands, add no specialisation."""
    from numba.core import event

    from shared.numba_cache import compiled_signatures

    board, cmd = _active_loopback(), Command()
    before = compiled_signatures()
    assert any(name.startswith("hal._kernels.") for name in before)
    with event.install_recorder("numba:compile") as recorder:
        for k, force in enumerate((1.0, 5000.0, np.nan)):
            board.read(k * 1_000_000, 1_000_000)
            cmd.force_n[:] = force
            cmd.aux_v[:] = [k, np.inf]
            board.write(k * 1_000_000, 1_000_000, cmd)
    assert recorder.buffer == []
    assert compiled_signatures() == before
    board.close()


def test_every_read_carries_its_time_and_period():
    """Feedback.t_ns and period_ns are the read's on every path: not ready, the device
    logic's, a port that fails or raises, inputs the device logic refuses, closed."""
    config = load_config(None, ["hal.board=loopback"])
    board = Board(BadInputsPort(config), config)
    seen = []

    def read(t_ns, period_ns):
        fb = board.read(t_ns, period_ns)
        seen.append((fb.t_ns, fb.period_ns) == (t_ns, period_ns))

    read(5, 7)                                          # not configured
    board.configure(0)
    read(1_000_000, 1_000_000)                          # the compiled device logic
    read(2_000_000, 500_000)
    for bug in ("size", "type"):                        # refused by the device logic
        board.port.bug = bug
        read(3_000_000 + len(seen), 250_000 + len(seen))     # distinct times
    board.close()
    read(9_000_000, 123)                                # closed
    flaky = Board(FlakyPort(config), config)
    flaky.configure(0)
    flaky.port.fail = True                              # the port raises
    fb = flaky.read(4_000_000, 333)
    seen.append((fb.t_ns, fb.period_ns) == (4_000_000, 333))
    flaky.close()
    assert seen == [True] * 7, seen
