"""Fault injection into the simulated board, through its normal data path.

Faults come from ``[plant.faults]`` or from this API (``SimPort.inject``), and so do the
disturbances (``[plant.disturbance]`` or ``inject.disturbance``): all are scheduled, applied
and logged one way. Each takes effect at the first read or write at or after its plant time
(so with a resolution of one servo period): the counters, DACs, amplifiers and plant then
misbehave, and the DSP sees only what a real board would show (a count jump, a counter that
stops, a DAC that ignores its writes, an amplifier-fault input, a platform pushed off
course). The injector holds the schedule only; the port hands it the devices to act on.
"""

from __future__ import annotations

from hal._port import N_DAC
from hal.sim._disturbance import Disturbance
from shared.clock import seconds_to_ns
from shared.names import leg_index as _leg_index


class FaultInjector:
    """Scheduled faults of one simulated board. Times are plant time in seconds; ``None``
    means now (the next read or write). Legs are numbered 1..6, DAC channels 0..7."""

    def __init__(self):
        self._pending: list[tuple[int, str, tuple]] = []    # (at, kind, args), by time
        self.next_ns = _NEVER
        self.log: list[tuple[int, str, tuple]] = []   # (plant time applied, kind, args)

    # ---- the API -----------------------------------------------------------------------
    def encoder_jump(self, leg: int, counts: int, at_s: float | None = None) -> None:
        """Counter of ``leg`` jumps by ``counts`` (lost or spurious pulses)."""
        self._add(at_s, "encoder_jump", (_leg_index(leg), int(counts)))

    def encoder_freeze(self, leg: int, at_s: float | None = None) -> None:
        """Counter of ``leg`` stops counting (encoder cable off)."""
        self._add(at_s, "encoder_freeze", (_leg_index(leg),))

    def dac_stuck(self, channel: int, volts: float, at_s: float | None = None) -> None:
        """DAC ``channel`` holds ``volts`` whatever is written, watchdog included."""
        if not 0 <= int(channel) < N_DAC:
            raise ValueError(f"channel: found {channel!r}, expected 0..{N_DAC - 1}")
        self._add(at_s, "dac_stuck", (int(channel), float(volts)))

    def amplifier_fault(self, leg: int, at_s: float | None = None) -> None:
        """Amplifier of ``leg`` trips: no force, fault input set, latched until reset."""
        self._add(at_s, "amplifier_fault", (_leg_index(leg),))

    def disturbance(self, force_n=(0, 0, 0), torque_nm=(0, 0, 0), duration_s: float = 1.0,
                    at_s: float | None = None, sine_force_n=(0, 0, 0),
                    sine_frequency_hz: float = 0.0) -> None:
        """An extra wrench on the platform's COM for ``duration_s`` from when it is applied
        (its sine's phase counts from there)."""
        self._add(at_s, "disturbance", (force_n, torque_nm, sine_force_n, sine_frequency_hz,
                                        seconds_to_ns(duration_s)))

    def from_config(self, plant) -> None:
        """Schedule the enabled faults of ``[plant.faults]`` and the ``[plant.disturbance]``
        of a PlantConfig ``plant``."""
        faults = plant.faults
        if faults.encoder_jump.enabled:
            c = faults.encoder_jump
            self.encoder_jump(c.leg, c.counts, c.at_s)
        if faults.encoder_freeze.enabled:
            self.encoder_freeze(faults.encoder_freeze.leg, faults.encoder_freeze.at_s)
        if faults.dac_stuck.enabled:
            c = faults.dac_stuck
            self.dac_stuck(c.channel, c.volts, c.at_s)
        if faults.amplifier.enabled:
            self.amplifier_fault(faults.amplifier.leg, faults.amplifier.at_s)
        if plant.disturbance.duration_s > 0:
            c = plant.disturbance
            self.disturbance(c.force_n, c.torque_nm, c.duration_s, at_s=c.start_s,
                             sine_force_n=c.sine_force_n, sine_frequency_hz=c.sine_frequency_hz)

    # ---- applied by the port -----------------------------------------------------------
    def _add(self, at_s, kind, args) -> None:
        at_ns = -1 if at_s is None else seconds_to_ns(float(at_s))
        self._pending.append((at_ns, kind, args))
        self._pending.sort(key=lambda item: item[0])    # stable: ties keep their order
        self.next_ns = self._pending[0][0]

    def apply_due(self, t_ns: int, devices) -> None:
        """Apply to ``devices`` (SimDevices) every fault due at plant time ``t_ns`` (call
        when t_ns >= next_ns); the caller then drives the devices' new state to the pins."""
        while self._pending and self._pending[0][0] <= t_ns:
            _, kind, args = self._pending.pop(0)
            if kind == "encoder_jump":
                devices.encoders.jump(*args)
            elif kind == "encoder_freeze":
                devices.encoders.freeze(*args)
            elif kind == "dac_stuck":
                devices.dacs.stick(*args)
            elif kind == "amplifier_fault":
                devices.amplifiers.trip(*args)
            elif kind == "disturbance":
                force, torque, sine, freq, duration_ns = args
                devices.plant.disturbances.append(
                    Disturbance(force, torque, sine, freq, t_ns, duration_ns))
            self.log.append((t_ns, kind, args))
        self.next_ns = self._pending[0][0] if self._pending else _NEVER


_NEVER = 1 << 62
