"""The simulated board where the older tests did not look: the amplifiers' clip at the TRUE
peak force, Coulomb friction with the brakes released, substeps never longer than the
configured step, a sine disturbance's phase, the current monitors' noise, the fault
injector's ordering."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hal import Command
from tests.hal.sim_helpers import PERIOD_NS, injector, run, sim_config, static_forces

NO_FRICTION = "plant.coulomb_friction_n=[0, 0, 0, 0, 0, 0]"


def enabled(force_n) -> Command:
    cmd = Command()
    cmd.enable = True
    cmd.force_n[:] = force_n
    return cmd


def test_amplifiers_clip_at_the_plants_peak_force_not_the_nominal_one(make_sim):
    """The controller's model says 720 N; the true drives give at most 500 N. The board lets
    600 N through (below its own, nominal clip); the drives clip it, and the plant and the
    current monitors see 500 N."""
    board = make_sim("plant.actuator.force_peak_n=500", "plant.adc.noise_rms_v=0")
    assert board.config.machine.actuator.force_peak_n == 720.0
    board.activate()
    board.read(0, PERIOD_NS)
    board.write(0, PERIOD_NS, enabled([600, -600, 400, -400, 5000, 0]))
    expected = np.array([500, -500, 400, -400, 500, 0])
    lsb_n = 72.0 * 10 / 2048              # the force of one DAC code (72 N/V): 0.35 N
    force = board.port.amplifiers.force_n
    assert force[[0, 1, 4]].tolist() == [500, -500, 500]          # clipped exactly
    assert force == pytest.approx(expected, abs=lsb_n / 2)        # the rest: quantised only
    assert board.port.plant.data.ctrl[:6].tolist() == force.tolist()  # what the plant felt
    fb = board.read(PERIOD_NS, PERIOD_NS)
    amps = expected / board.config.plant.amplifier.force_per_amp_n_per_a
    lsb_a = 10 / 2048 * board.config.hal.scaling.current_per_volt_a_per_v
    assert fb.motor_current_a == pytest.approx(amps, abs=lsb_a)


def _push(board, extra_n: float, cycles: int = 40) -> np.ndarray:
    """Drives on (brakes released) from rest: the static holding forces plus ``extra_n`` on
    every leg for ``cycles`` ms; the legs' true rates (6,) m/s at the end."""
    board.activate()
    cmd = enabled(static_forces(board) + extra_n)
    run(board, lambda fb: cmd, 0, cycles)
    return board.port.plant.leg_rates().copy()


def test_coulomb_friction_acts_while_the_brakes_are_released(make_sim):
    """10 N of friction a leg (the default plant): a 6 N push does not start the legs, a
    30 N push drives them with 30 - 10 = 20 N, 2/3 of what the frictionless plant gets
    (measured 0.6689..0.6692; the 0.01 margin covers the frictionless plant's own slow drift
    from the static forces, ~1 % of the speed)."""
    assert sim_config().plant.coulomb_friction_n.tolist() == [10.0] * 6
    held, free = _push(make_sim(), 6.0), _push(make_sim(NO_FRICTION), 6.0)
    assert np.abs(held).max() < 1e-6 and free.min() > 5e-3
    rub, slide = _push(make_sim(), 30.0), _push(make_sim(NO_FRICTION), 30.0)
    assert slide.min() > 0.04
    assert rub / slide == pytest.approx(np.full(6, 2 / 3), abs=0.01)


@pytest.mark.parametrize("timestep_s, period_ns", [
    (0.0003, 1_000_000),        # 3.33 steps a period: 4 of 0.25 ms
    (0.0004, 1_000_000),        # 2.5: 3 of 0.333 ms
    (0.0005, 700_000),          # 1.4: 2 of 0.35 ms
    (0.0005, 1_000_001),        # one ns over two steps: 3
])
def test_substeps_are_never_longer_than_the_configured_step(make_sim, timestep_s, period_ns):
    board = make_sim(f"hal.sim.timestep_s={timestep_s}")
    plant = board.port.plant
    n = math.ceil(period_ns * 1e-9 / timestep_s - 1e-9)
    for k in range(3):
        t0 = plant.data.time
        board.read(k * period_ns, period_ns)
        board.write(k * period_ns, period_ns, Command())
        h = plant.model.opt.timestep
        assert h <= timestep_s * (1 + 1e-12)
        assert h == pytest.approx(period_ns * 1e-9 / n, rel=1e-12)   # equal, as few as fit
        assert plant.data.time - t0 == pytest.approx(period_ns * 1e-9, rel=1e-9)
    assert plant.time_ns == 3 * period_ns


def test_a_sine_disturbance_starts_at_phase_zero_at_its_own_start(make_sim):
    """Added at 10.3 ms, applied at the first call after (10.5 ms at 0.5 ms periods); each
    write's one substep starts at the plant time T it is written at, so the platform then
    carries 50 N sin(2 pi 20 Hz (T - 10.5 ms)) along x: 0 at its start, not at plant time 0."""
    period_ns = 500_000
    board = make_sim("hal.sim.timestep_s=0.0005")
    plant = board.port.plant
    injector(board).disturbance(sine_force_n=(50, 0, 0), sine_frequency_hz=20.0,
                                duration_s=0.1, at_s=0.0103)
    wrench = plant.data.xfrc_applied[plant.pm.platform_body]
    seen, cmd = [], Command()
    for k in range(60):
        t_ns = k * period_ns
        board.read(t_ns, period_ns)
        board.write(t_ns, period_ns, cmd)
        seen.append((t_ns, wrench[0]))
    ((start_ns, kind, _),) = injector(board).log
    assert kind == "disturbance" and start_ns == 21 * period_ns
    t_ns, fx = np.array(seen).T
    expected = np.where(t_ns >= start_ns,
                        50.0 * np.sin(2 * np.pi * 20.0 * (t_ns - start_ns) * 1e-9), 0.0)
    assert fx[21] == 0.0 and fx[22] == pytest.approx(50 * math.sin(2 * math.pi * 0.01))
    assert np.abs(fx - expected).max() < 1e-9      # measured: 0 (the same expression)


@pytest.mark.parametrize("noise_v", [0.02, 0.05])
def test_current_monitors_carry_the_configured_noise(make_sim, noise_v):
    """At zero force (drives off) the six monitor inputs read noise only: rms over 1800
    readings within 6 % of the configured value (the estimate's own spread is ~1.7 %, the
    rounding to 4.9 mV codes adds 0.3 % at 20 mV), mean within 3 mV of 0."""
    board = make_sim(f"plant.adc.noise_rms_v={noise_v}")
    monitors = np.array([board.read(0, PERIOD_NS).adc_v[:6].copy() for _ in range(300)])
    assert np.all(board.port.amplifiers.force_n == 0.0)
    rms = np.sqrt(np.mean(monitors**2))
    assert rms == pytest.approx(noise_v, rel=0.06)
    assert abs(monitors.mean()) < 0.003
    assert np.std(monitors, axis=0) == pytest.approx(np.full(6, noise_v), rel=0.2)


def test_no_noise_means_exact_zero_on_every_input(make_sim):
    board = make_sim("plant.adc.noise_rms_v=0")
    for _ in range(50):
        fb = board.read(0, PERIOD_NS)
        assert np.all(fb.adc_v == 0.0) and np.all(fb.motor_current_a == 0.0)


def test_a_fault_added_after_a_later_one_still_fires_on_time(make_sim):
    board = make_sim()
    faults = injector(board)
    faults.encoder_jump(2, 100, at_s=0.010)
    faults.encoder_jump(3, 200, at_s=0.004)          # added second, due first
    faults.encoder_freeze(5, at_s=0.007)
    before = board.read(0, PERIOD_NS).counts.copy()
    run(board, lambda fb: Command(), 0, 12)
    assert [(t_ns, kind) for t_ns, kind, _ in faults.log] == [
        (4 * PERIOD_NS, "encoder_jump"), (7 * PERIOD_NS, "encoder_freeze"),
        (10 * PERIOD_NS, "encoder_jump")]
    jumped = board.read(12 * PERIOD_NS, PERIOD_NS).counts - before
    assert jumped.tolist() == [0, 100, 200, 0, 0, 0]
