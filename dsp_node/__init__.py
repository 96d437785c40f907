"""The DSP process: the 1 ms servo tick (estimator, sliding-mode law, supervisor) and its loop.

- ``ServoCore(config)``: the tick, ``step(fb, setpoint, dynamics, command_word, pc_alive,
  t_ns, ...)``, a deterministic function of its state and inputs (no clock, no I/O);
- ``SlidingModeLaw`` / ``SlidingModeGains`` behind the ``Controller`` interface: eq. (9);
- ``TrackingObserver`` (and ``Differencer``, its reference): leg rates from the counts;
- ``Supervisor``: states, commands, latched causes (shared.servo_states);
- ``ServoLoop``: the real-time shell; ``python -m dsp_node`` (``spm dsp``) the process.

Imports ``shared`` and ``hal`` only; the PC reaches it through the DPRAM. docs/servo.md.
"""

import importlib

# Loaded on first use (PEP 562), not at import: ``python -m dsp_node`` imports this package
# first, and the kernels compile when their modules load (a minute on a new checkout). The
# process must hold its instance and answer signals before that (dsp_node._process).
_EXPORTS = {
    "Differencer": "dsp_node._estimator", "TrackingObserver": "dsp_node._estimator",
    "Controller": "dsp_node._law", "SlidingModeGains": "dsp_node._law",
    "SlidingModeLaw": "dsp_node._law", "ServoLoop": "dsp_node._loop",
    "ServoCore": "dsp_node._servo", "start_model": "dsp_node._servo",
    "Supervisor": "dsp_node._supervisor", "SupervisorLimits": "dsp_node._supervisor",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name not in _EXPORTS:
        raise AttributeError(f"module 'dsp_node' has no attribute {name!r}")
    value = getattr(importlib.import_module(_EXPORTS[name]), name)
    globals()[name] = value
    return value
