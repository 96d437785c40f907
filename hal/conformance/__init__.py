"""The conformance suite every board backend passes (python-can's back2back test, for boards).

Run it against any backend, installed or not, with one command::

    python -m hal.conformance NAME                   # a registered backend, e.g. sim
    python -m hal.conformance my_pkg.port:MyPort     # a RawPort class not yet registered
    python -m hal.conformance NAME --config my.toml  # with the machine's own config

(or, in this repository, ``pytest tests/hal/test_conformance.py --board NAME``).

The suite is safe on a real machine: it never enables the amplifiers. It checks the
lifecycle and its meaning (zero outputs outside ACTIVE), DAC quantisation and saturation
through the readback, the watchdog, the counters' consistency with the unwrapped counts,
the timer, and that read and write never raise. A backend whose class sets
``needs_wall_clock = True`` (real hardware) is run on the wall clock, with real sleeps.
"""
