"""The simulated board: a RawPort whose registers drive a MuJoCo plant of the true machine.

What it models: six 24-bit encoder counters (arbitrary count at power-up, wrap), eight
12-bit DACs with a watchdog, amplifiers in force mode (gain, saturation at the true peak
force, optional lag, fault input, holding brake while disabled), sixteen 12-bit ADCs (motor
current monitors with noise), an 18-bit timer, and faults injected through that data path.
What it does not model: quadrature errors and index pulses, converter non-linearity and
settling, bus latency, the motors' electrical dynamics, backlash, thermal drift.

Time (the board reads no clock; ``t_ns`` comes from the caller):

- ``lockstep``: each write advances the plant by exactly its ``period_ns`` under the new
  outputs; reads do not advance it. Deterministic whatever the t_ns values. A period longer
  than ``[hal.sim] max_catchup_s`` is clamped to it and the rest counted in ``skipped_ns``.
- ``realtime``: the plant follows t_ns (plant time = t_ns - t_ns at ``open``), lazily: every
  read or write first advances the plant to its own t_ns under the outputs on the pins now
  (those of the previous write), and a write then only latches its outputs, which act from
  that instant. So the read at t sees the machine at t, and the servo's compute delay
  (read -> write) is in the loop, as on the machine: a late write leaves the old command
  acting longer. A gap longer than ``[hal.sim] max_catchup_s`` is simulated only up to that;
  the rest is lost (``skipped_ns``).

The watchdog runs on t_ns: it fires once ``[hal.watchdog] timeout_s`` has elapsed since the
last write (a call exactly on the deadline finds it bitten). In lockstep the call that finds
it expired bites; in realtime the bite lands at its exact time inside the catch-up (the
outputs act until then), or, if the deadline fell in a skipped part of a gap, where the
simulated part ends.
"""

from __future__ import annotations

import numpy as np

from hal._port import (
    AMP_FAULT_SHIFT,
    N_DAC,
    N_LEGS,
    TIMER_BITS,
    VOLTS_PER_CODE,
    WATCHDOG_BITTEN,
    RawInputs,
    RawPort,
)
from shared.errors import StartupError

_TIMER_MASK = (1 << TIMER_BITS) - 1


class SimPort(RawPort):
    """The built-in ``sim`` backend. After ``open``: ``plant`` (true state), ``faults``
    (injection API), ``amplifiers``, ``encoders``, ``adc`` (the devices)."""

    name = "sim"
    needs_wall_clock = False

    def __init__(self, config):
        super().__init__(config)
        sim = config.hal.sim
        self.realtime = sim.mode == "realtime"
        self.timer_hz = int(sim.timer_hz)
        self.timeout_ns = round(config.hal.watchdog.timeout_s * 1e9)
        self.max_catchup_ns = round(sim.max_catchup_s * 1e9)
        self.plant = None
        self.skipped_ns = 0

    # ---- lifecycle -------------------------------------------------------------------
    def open(self, t_ns: int) -> None:
        try:
            from hal.sim._plant import Plant
        except ModuleNotFoundError as exc:
            raise StartupError(f"board 'sim': needs the Python package {exc.name!r} "
                               "(pip install mujoco)") from exc
        from hal.sim._devices import Adc, Amplifiers, Encoders
        from hal.sim._faults import FaultInjector
        from hal.sim._plant import Disturbance

        cfg, plant_cfg = self.config, self.config.plant
        sim, true = cfg.hal.sim, plant_cfg.machine
        self.plant = Plant(true, plant_cfg.coulomb_friction_n, max_step_s=sim.timestep_s,
                           integrator=sim.integrator,
                           closure_timeconst_steps=sim.closure_timeconst_steps,
                           closure_impedance=sim.closure_impedance,
                           brake_force_n=plant_cfg.amplifier.brake_force_n)
        self.plant.set_pose(np.asarray(sim.initial_pose, float))
        rng = np.random.default_rng(sim.seed)
        amp = plant_cfg.amplifier
        self.amplifiers = Amplifiers(amp.force_per_volt_n_per_v, true.actuator.force_peak_n,
                                     amp.lag_s)
        self.encoders = Encoders(true.actuator.metres_per_count, self.plant.leg_lengths(),
                                 rng.integers(0, 1 << 24, N_LEGS))
        self.adc = Adc(1.0 / cfg.hal.scaling.current_per_volt_a_per_v,
                       1.0 / amp.force_per_amp_n_per_a, plant_cfg.adc.noise_rms_v, rng)
        if plant_cfg.disturbance.duration_s > 0:
            self.plant.disturbances.append(Disturbance.from_config(plant_cfg.disturbance))
        self.faults = FaultInjector(self)
        self.faults.from_config(plant_cfg.faults)
        self.written_codes = np.zeros(N_DAC, dtype=np.int64)
        self.out_codes = np.zeros(N_DAC, dtype=np.int64)    # what the DAC pins carry
        self.stuck = np.zeros(N_DAC, dtype=bool)
        self.stuck_codes = np.zeros(N_DAC, dtype=np.int64)
        self._volts = np.zeros(N_LEGS)
        self._brakes_released = -1     # unknown: set on the first _drive
        self.enable = 0
        self.bitten = False
        self.bitten_at_ns = -1         # plant time of the last bite
        self.armed = False
        self.epoch_ns = t_ns           # realtime: plant time = t_ns - epoch_ns
        self.deadline_ns = 0           # caller's time (t_ns) at which the watchdog fires
        self._drive()

    def close(self) -> None:
        if self.plant is not None:
            self.written_codes[:] = 0
            self.enable = 0
            self._drive()

    def reset(self, t_ns: int) -> None:
        super().reset(t_ns)
        self.bitten = False
        self.armed = False
        self.written_codes[:] = 0
        self.enable = 0
        self.amplifiers.reset()
        self._drive()

    # ---- registers -------------------------------------------------------------------
    def read_inputs(self, t_ns: int, inputs: RawInputs) -> bool:
        self._to_time(t_ns)
        if self.faults.next_ns <= self.plant.time_ns:
            self.faults.apply_due(self.plant.time_ns)
            self._drive()
        self.encoders.sample(self.plant.leg_lengths(), inputs.counters)
        self.adc.sample(self.amplifiers.force_n, inputs.adc_codes)
        inputs.dac_readback_codes[:] = self.out_codes
        inputs.timer_ticks = (t_ns * self.timer_hz // 1_000_000_000) & _TIMER_MASK
        inputs.status = ((self.amplifiers.fault << AMP_FAULT_SHIFT)
                         | (WATCHDOG_BITTEN if self.bitten else 0))
        inputs.amp_enabled = self.amplifiers.enabled & ~self.amplifiers.fault
        if self.plant.diverged:          # the board's "hardware" is broken: an I/O error
            self.io_error = True
            return False
        return True

    def write_outputs(self, t_ns: int, period_ns: int, dac_codes: np.ndarray,
                      amp_enable: int) -> bool:
        self._to_time(t_ns)                # realtime: the old outputs act until now
        if not self.bitten:
            self.written_codes[:] = dac_codes
            self.enable = amp_enable
            self.armed = True
            self.deadline_ns = t_ns + self.timeout_ns
        if self.faults.next_ns <= self.plant.time_ns:
            self.faults.apply_due(self.plant.time_ns)
        self._drive()
        if not self.realtime:              # lockstep: one period under the new outputs
            step_ns = period_ns
            if step_ns > self.max_catchup_ns:      # e.g. a unit slip: clamped, counted
                self.skipped_ns += step_ns - self.max_catchup_ns
                step_ns = self.max_catchup_ns
            self.plant.advance(step_ns, self.amplifiers)
        return True

    def stick_dac(self, channel: int, volts: float) -> None:
        """DAC ``channel`` holds ``volts`` from now (fault injection)."""
        self.stuck[channel] = True
        self.stuck_codes[channel] = int(np.clip(round(volts / VOLTS_PER_CODE), -2048, 2047))
        self._drive()

    # ---- time ------------------------------------------------------------------------
    def _to_time(self, t_ns: int) -> None:
        """Bring the board to the caller's time: the watchdog, and in realtime the plant."""
        if self.realtime:
            self._catch_up(t_ns)
        elif self.armed and not self.bitten and t_ns >= self.deadline_ns:
            self._bite()

    def _bite(self) -> None:
        self.bitten = True
        self.bitten_at_ns = self.plant.time_ns
        self.written_codes[:] = 0
        self.enable = 0
        self._drive()

    def _catch_up(self, t_ns: int) -> None:
        """Realtime: advance the plant to plant time t_ns - epoch under the present outputs,
        biting on the way at the watchdog's deadline; beyond ``max_catchup`` the rest of the
        gap is lost (the host stole the CPU): skipped_ns, and the epoch moves on."""
        plant = self.plant
        target = t_ns - self.epoch_ns
        bite_at = (self.deadline_ns - self.epoch_ns
                   if self.armed and not self.bitten and t_ns >= self.deadline_ns else None)
        excess = target - plant.time_ns - self.max_catchup_ns
        if excess > 0:
            self.skipped_ns += excess
            self.epoch_ns += excess
            target -= excess
        if bite_at is not None:            # in the skipped part: where the simulation ends
            plant.advance(min(bite_at, target) - plant.time_ns, self.amplifiers)
            self._bite()
        plant.advance(target - plant.time_ns, self.amplifiers)

    def _drive(self) -> None:
        """Propagate registers to the pins: DAC outputs, amplifier inputs, brakes."""
        out = self.out_codes
        out[:] = self.written_codes
        np.copyto(out, self.stuck_codes, where=self.stuck)
        np.multiply(out[:N_LEGS], VOLTS_PER_CODE, out=self._volts)
        amps = self.amplifiers
        amps.command(self._volts, self.enable)
        if amps.active_mask != self._brakes_released:
            self._brakes_released = amps.active_mask
            self.plant.set_brakes(~amps.active)

