"""The simulated board: a RawPort whose registers drive a MuJoCo plant of the true machine.

What it models: six 24-bit encoder counters (arbitrary count at power-up, wrap), eight
12-bit DACs with a watchdog, amplifiers in force mode (gain, saturation at the true peak
force, optional lag, fault input, holding brake while disabled), sixteen 12-bit ADCs (motor
current monitors with noise), an 18-bit timer, and faults injected through that data path.
What it does not model: quadrature errors and index pulses, converter non-linearity and
settling, bus latency, the motors' electrical dynamics, backlash, thermal drift.

Time (the board reads no clock; ``t_ns`` comes from the caller; the runner chooses the
timing with ``create_board(config, timing=...)``):

- ``lockstep``: each write advances the plant by exactly its ``period_ns`` under the new
  outputs; reads do not advance it. Deterministic whatever the t_ns values. A period longer
  than ``[hal.sim] max_catchup_s`` is clamped to it and the rest counted in ``skipped_ns``.
- ``realtime``: the plant follows t_ns, lazily, from the first read or write after the board
  is first activated (plant time = t_ns - t_ns of that call + plant time then; until then
  the plant stands still, so a slow configure is not simulated as a gap): every read or
  write first advances the plant to its own t_ns under the outputs on the pins now (those
  of the previous write), and a write then only latches its outputs, which act from that
  instant. So the read at t sees the machine at t, and the servo's compute delay
  (read -> write) is in the loop, as on the machine: a late write leaves the old command
  acting longer. A gap longer than ``[hal.sim] max_catchup_s`` is simulated only up to that;
  the rest is lost (``skipped_ns``).

The watchdog (hal.SoftwareWatchdog) runs on t_ns: it fires once ``[hal.watchdog] timeout_s``
has elapsed since the last write (a call exactly on the deadline finds it bitten). In
lockstep, and in realtime before the plant's clock runs, the call that finds it expired
bites; in realtime the bite lands at its exact time inside the catch-up (the outputs act
until then), or, if the deadline fell in a skipped part of a gap, where the simulated part
ends.
"""

from __future__ import annotations

import numpy as np

from hal._port import AMP_FAULT_SHIFT, N_LEGS, WATCHDOG_BITTEN, RawInputs, RawPort
from hal._watchdog import BoardTimer, SoftwareWatchdog
from hal.sim._faults import FaultInjector
from shared.clock import seconds_to_ns
from shared.errors import StartupError


class SimPort(RawPort):
    """The built-in ``sim`` backend.

    ``inject``: the fault-injection API (schedules from ``[plant.faults]`` and
    ``[plant.disturbance]`` already in it); ``watchdog``; ``skipped_ns``; ``bitten_at_ns``
    (plant time of the last bite, -1: none). After ``open``: ``devices`` (SimDevices: the
    plant, DAC pins, amplifiers, encoders, ADC) and, for short, ``plant`` and ``amplifiers``.
    """

    name = "sim"
    needs_wall_clock = False

    def __init__(self, config):
        super().__init__(config)
        sim = config.hal.sim
        self.timer_hz = int(sim.timer_hz)
        self.max_catchup_ns = seconds_to_ns(sim.max_catchup_s)
        self.watchdog = SoftwareWatchdog(seconds_to_ns(config.hal.watchdog.timeout_s))
        self.timer = BoardTimer(self.timer_hz)
        self.inject = FaultInjector()
        self.inject.from_config(config.plant)
        self.devices = None            # SimDevices, built by open (MuJoCo loads there)
        self.skipped_ns = 0
        self.bitten_at_ns = -1
        self._epoch_ns = None          # realtime, once running: plant time = t_ns - epoch
        self._starting = False         # realtime: the next call starts the plant's clock
        self._limit_ns = 0             # realtime: plant time the present catch-up stops at

    @property
    def plant(self):
        """The true machine (``devices.plant``); None before ``open``."""
        return None if self.devices is None else self.devices.plant

    @property
    def amplifiers(self):
        """The servo amplifiers (``devices.amplifiers``); None before ``open``."""
        return None if self.devices is None else self.devices.amplifiers

    # ---- lifecycle -------------------------------------------------------------------
    def open(self, t_ns: int) -> None:
        try:
            from hal.sim._plant import Plant
        except ModuleNotFoundError as exc:
            raise StartupError(f"board 'sim': needs the Python package {exc.name!r} "
                               "(pip install mujoco)") from exc
        from hal.sim._devices import Adc, Amplifiers, DacPins, Encoders, SimDevices

        cfg, plant_cfg = self.config, self.config.plant
        sim, true, amp = cfg.hal.sim, plant_cfg.machine, plant_cfg.amplifier
        plant = Plant(true, plant_cfg.coulomb_friction_n, max_step_s=sim.timestep_s,
                      integrator=sim.integrator,
                      closure_timeconst_steps=sim.closure_timeconst_steps,
                      closure_impedance=sim.closure_impedance,
                      brake_force_n=amp.brake_force_n)
        plant.set_pose(np.asarray(cfg.hal.sim_power_up_pose, float))
        rng = np.random.default_rng(sim.seed)
        self.devices = SimDevices(
            plant, DacPins(),
            Amplifiers(amp.force_per_volt_n_per_v, true.actuator.force_peak_n, amp.lag_s),
            Encoders(true.actuator.metres_per_count, plant.leg_lengths(),
                     rng.integers(0, 1 << 24, N_LEGS)),
            Adc(1.0 / cfg.hal.scaling.current_per_volt_a_per_v,
                1.0 / amp.force_per_amp_n_per_a, plant_cfg.adc.noise_rms_v, rng))
        self.devices.drive()

    def on_activate(self) -> None:
        if self.timing == "realtime" and self._epoch_ns is None:
            self._starting = True

    def close(self) -> None:
        if self.devices is not None:
            self.devices.outputs_off()

    def reset(self, t_ns: int) -> None:
        super().reset(t_ns)
        self.watchdog.reset()
        self.devices.amplifiers.reset()
        self.devices.outputs_off()

    def preset_counters(self, t_ns: int, counts: np.ndarray) -> None:
        """The counters are programmable: they show ``counts`` at the present lengths."""
        self._to_time(t_ns)
        self.devices.encoders.preset(self.devices.plant.leg_lengths(), counts)

    # ---- registers -------------------------------------------------------------------
    def read_inputs(self, t_ns: int, inputs: RawInputs) -> bool:
        dev = self.devices
        if dev is None:                  # not open: nothing to read
            self.io_error = True
            return False
        self._to_time(t_ns)
        plant, amps = dev.plant, dev.amplifiers
        if self.inject.next_ns <= plant.time_ns:
            self.inject.apply_due(plant.time_ns, dev)
            dev.drive()
        dev.encoders.sample(plant.leg_lengths(), inputs.counters)
        dev.adc.sample(amps.force_n, inputs.adc_codes)
        inputs.dac_readback_codes[:] = dev.dacs.out
        inputs.timer_ticks = self.timer.ticks(t_ns)
        inputs.status = ((amps.fault << AMP_FAULT_SHIFT)
                         | (WATCHDOG_BITTEN if self.watchdog.bitten else 0))
        inputs.amp_enabled = amps.enabled & ~amps.fault
        if plant.diverged:               # the board's "hardware" is broken: an I/O error
            self.io_error = True
            return False
        return True

    def write_outputs(self, t_ns: int, period_ns: int, dac_codes: np.ndarray,
                      amp_enable: int) -> bool:
        dev = self.devices
        if dev is None:
            self.io_error = True
            return False
        self._to_time(t_ns)                # realtime: the old outputs act until now
        if self.watchdog.refresh(t_ns):    # a bitten watchdog ignores writes until reset
            dev.dacs.written[:] = dac_codes
            dev.enable = amp_enable
        plant = dev.plant
        if self.inject.next_ns <= plant.time_ns:
            self.inject.apply_due(plant.time_ns, dev)
        dev.drive()
        if self.timing == "lockstep":      # one period under the new outputs
            step_ns = period_ns
            if step_ns > self.max_catchup_ns:      # e.g. a unit slip: clamped, counted
                self.skipped_ns += step_ns - self.max_catchup_ns
                step_ns = self.max_catchup_ns
            plant.advance(step_ns, dev.amplifiers)
        return True

    def truth_into(self, leg_length_m: np.ndarray, pose_m_rad: np.ndarray) -> bool:
        """The plant's true leg lengths and pose now (reads do not advance it, so at the
        instant of the last read)."""
        plant = self.plant
        if plant is None:
            return False
        leg_length_m[:] = plant.leg_lengths()
        plant.pose_into(pose_m_rad)
        return True

    # ---- time ------------------------------------------------------------------------
    def _to_time(self, t_ns: int) -> None:
        """Bring the board to the caller's time: the watchdog, and in realtime the plant."""
        if self._starting:                 # the first call after activate: the clock starts
            self._starting = False
            self._epoch_ns = t_ns - self.devices.plant.time_ns
        if self._epoch_ns is not None:
            self._catch_up(t_ns)
        else:                              # the plant does not follow t_ns
            self.watchdog.run_until(t_ns, _stand_still, self._bite)

    def _bite(self) -> None:
        self.watchdog.bite()
        self.bitten_at_ns = self.devices.plant.time_ns
        self.devices.outputs_off()

    def _catch_up(self, t_ns: int) -> None:
        """Realtime: advance the plant to plant time t_ns - epoch under the present outputs,
        biting on the way at the watchdog's deadline; beyond ``max_catchup`` the rest of the
        gap is lost (the host stole the CPU): skipped_ns, and the epoch moves on."""
        target = t_ns - self._epoch_ns
        excess = target - self.devices.plant.time_ns - self.max_catchup_ns
        self._limit_ns = target
        if excess > 0:
            self.skipped_ns += excess
            self._limit_ns = target - excess
        # A bite whose deadline fell in the skipped part lands where the simulation ends.
        self.watchdog.run_until(t_ns, self._advance_to, self._bite)
        if excess > 0:
            self._epoch_ns += excess

    def _advance_to(self, t_ns: int) -> None:
        """Realtime: the plant to plant time t_ns - epoch, at most to ``_limit_ns``."""
        plant = self.devices.plant
        plant.advance(min(t_ns - self._epoch_ns, self._limit_ns) - plant.time_ns,
                      self.devices.amplifiers)


def _stand_still(t_ns: int) -> None:
    """The plant before its clock runs (or in lockstep): calls do not advance it."""
