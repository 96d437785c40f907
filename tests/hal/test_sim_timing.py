"""Who chooses the simulated board's time: the runner (create_board's ``timing``), and the
realtime plant's clock starting at activation, not at configure."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from hal import Command, Status, create_board
from hal.sim import SimPort
from shared.errors import ConfigError, StartupError
from tests.hal.sim_helpers import PERIOD_NS, sim_config

REPO = Path(__file__).resolve().parents[2]
CONFIGURE_NS = 220_000_000        # about what building the MuJoCo model takes


def test_the_runner_chooses_the_timing():
    config = sim_config()
    assert create_board(config).port.timing == "realtime"       # the real-time loop's
    assert create_board(config, timing="lockstep").port.timing == "lockstep"
    assert create_board(config, "loopback", timing="lockstep").port.timing == "lockstep"
    with pytest.raises(StartupError, match=r"board 'sim': timing 'fast', expected one of "
                                           r"'realtime', 'lockstep'"):
        create_board(config, timing="fast")


def test_a_board_on_the_wall_clock_refuses_lockstep():
    name = "tests.hal.conformance_mutants:WallLoopback"
    with pytest.raises(StartupError, match=f"board '{name}': cannot run in lock-step: .*"
                                           r"\(needs_wall_clock\)"):
        create_board(sim_config(), name, timing="lockstep")
    assert create_board(sim_config(), name).port.timing == "realtime"


@pytest.mark.parametrize("key", ["hal.sim.mode=realtime", "plant.faults.disturbance.start_s=1"])
def test_the_removed_keys_are_refused(key):
    with pytest.raises(ConfigError, match="an unknown key"):
        sim_config(key)


def test_a_slow_configure_is_neither_a_gap_nor_a_catch_up(make_sim):
    """Realtime: configured at 0, activated 220 ms later. The first cycle finds the plant
    where configure left it (nothing skipped, nothing simulated), and from there the plant
    follows t_ns."""
    board = make_sim(timing="realtime")
    plant = board.port.plant
    assert board.read(CONFIGURE_NS // 2, PERIOD_NS).status & Status.NOT_ACTIVE == 0
    assert plant.time_ns == 0                        # INACTIVE, never activated: it waits
    board.activate()
    t = CONFIGURE_NS
    board.read(t, PERIOD_NS)
    assert plant.time_ns == 0 and board.port.skipped_ns == 0
    board.write(t + 300_000, PERIOD_NS, Command())
    assert plant.time_ns == 300_000
    board.read(t + PERIOD_NS, PERIOD_NS)
    assert plant.time_ns == PERIOD_NS and board.port.skipped_ns == 0


def test_the_plant_clock_keeps_running_across_a_deactivation(make_sim):
    board = make_sim(timing="realtime")
    board.activate()
    board.read(5 * PERIOD_NS, PERIOD_NS)             # starts here
    board.deactivate(7 * PERIOD_NS)
    board.read(9 * PERIOD_NS, PERIOD_NS)
    assert board.port.plant.time_ns == 4 * PERIOD_NS
    board.activate()                                 # no second start
    board.read(12 * PERIOD_NS, PERIOD_NS)
    assert board.port.plant.time_ns == 7 * PERIOD_NS


def test_the_watchdog_bites_before_the_plant_clock_runs(make_sim):
    """Realtime, INACTIVE: the plant waits, the watchdog (armed by the zeroing writes) does
    not."""
    board = make_sim("hal.watchdog.timeout_s=0.005", timing="realtime")
    board.write(0, PERIOD_NS, Command())
    assert board.read(4 * PERIOD_NS, PERIOD_NS).status & Status.WATCHDOG == 0
    assert board.read(5 * PERIOD_NS, PERIOD_NS).status & Status.WATCHDOG
    assert board.port.bitten_at_ns == 0 and board.port.plant.time_ns == 0


def test_lockstep_ignores_the_activation_time(make_sim):
    board = make_sim()
    board.activate()
    board.read(CONFIGURE_NS, PERIOD_NS)
    board.write(CONFIGURE_NS, PERIOD_NS, Command())
    assert board.port.plant.time_ns == PERIOD_NS


def test_the_injector_exists_before_open_and_acts_on_the_devices():
    """Faults scheduled on a port that is not open yet apply once it is (here at the first
    read, inside configure); the injector holds the schedule, not the port."""
    plain, jumped = (create_board(sim_config(), timing="lockstep") for _ in range(2))
    port = jumped.port
    assert isinstance(port, SimPort) and port.devices is None and port.plant is None
    port.inject.encoder_jump(2, 700)
    assert vars(port.inject).keys() == {"_pending", "next_ns", "log"}
    for board in (plain, jumped):
        board.configure(0)
    try:
        assert port.inject.log == [(0, "encoder_jump", (1, 700))]
        offsets = port.devices.encoders.offset - plain.port.devices.encoders.offset
        assert offsets.tolist() == [0, 700, 0, 0, 0, 0]
    finally:
        plain.close()
        jumped.close()


def test_sim_port_is_built_without_mujoco():
    """The port and its injector exist before open; MuJoCo loads only in open."""
    code = ("import sys; from hal.sim import SimPort; from shared.config import load_config; "
            "p = SimPort(load_config()); p.inject.disturbance(force_n=[1, 0, 0]); "
            "print('mujoco' in sys.modules)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=REPO, env=dict(os.environ, PYTHONPATH=str(REPO)), timeout=120)
    assert done.stdout.strip() == "False", done.stdout + done.stderr
