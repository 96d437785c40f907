"""The DSP process: the 1 ms servo tick (estimator, sliding-mode law, supervisor) and its loop.

- ``ServoCore(config)``: the tick, ``step(fb, setpoint, dynamics, command_word, pc_alive,
  t_ns, ...)``, a deterministic function of its state and inputs (no clock, no I/O);
- ``SlidingModeLaw`` / ``SlidingModeGains`` behind the ``Controller`` interface: eq. (9);
- ``TrackingObserver`` (and ``Differencer``, its reference): leg rates from the counts;
- ``Supervisor``: states, commands, latched causes (shared.servo_states);
- ``ServoLoop``: the real-time shell; ``python -m dsp_node`` (``spm dsp``) the process.

Imports ``shared`` and ``hal`` only; the PC reaches it through the DPRAM. docs/servo.md.
"""

from dsp_node._estimator import Differencer, TrackingObserver
from dsp_node._law import Controller, SlidingModeGains, SlidingModeLaw
from dsp_node._loop import ServoLoop
from dsp_node._servo import ServoCore, start_model
from dsp_node._supervisor import Supervisor, SupervisorLimits

__all__ = ["Controller", "Differencer", "ServoCore", "ServoLoop", "SlidingModeGains",
           "SlidingModeLaw", "Supervisor", "SupervisorLimits", "TrackingObserver", "start_model"]
