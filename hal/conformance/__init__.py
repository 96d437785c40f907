"""The conformance suite every board backend passes (python-can's back2back test, for boards).

Run it against any backend, installed or not, with one command::

    python -m hal.conformance NAME                   # a registered backend, e.g. sim
    python -m hal.conformance my_pkg.port:MyPort     # a RawPort class not yet registered
    python -m hal.conformance NAME --config my.toml  # with the machine's own config
    python -m hal.conformance NAME --config=my.toml  # the same
    python -m hal.conformance sim --timing realtime  # the board's other timing
    python -m hal.conformance NAME --test-timeout 10 # seconds per test (default 60)

(or, in this repository, ``pytest tests/hal/test_conformance.py --board NAME``; ``--board``
may be given more than once).

First the board is constructed, configured and closed once: if that fails, the one line
that says why and exit 2 (under pytest: its first test fails with that line, the others are
skipped as "not run"). Without pytest installed the command says how to get it (exit 2).
Each phase of each test runs under a deadline (hal.conformance._deadline: SIGALRM raises
inside the blocked call, faulthandler ends a call deaf to it), so a blocking driver fails
its test and the run goes on.

The suite cycles at the config's ``[dsp] period_ns`` and is safe on a real machine: it never
enables the amplifiers. It checks the lifecycle and its meaning (zero outputs right after
configure, outside ACTIVE and after close), DAC quantisation and saturation through the
readback, non-finite commands, the watchdog's timeout (no bite at 0.8 x, a bite by 1.2 x,
held until reset), the counters' consistency with the unwrapped counts, that they hold 24
bits (preset near 2^24 through the optional ``RawPort.preset_counters``; "not verified", a
skip, for a board without it), the timer, that read and write never raise, that not one of
300 cycles' port calls fails (``Board.port_failures``; a failure shows the driver's own
exception, ``Board.last_port_error``, with where it was raised), and that they allocate
little (tracemalloc over 200 cycles, generous bounds). A backend whose class sets
``needs_wall_clock = True`` (real hardware) is run on the wall clock, with real sleeps, in
``realtime`` timing; any other on a virtual clock
(shared.clock.VirtualClock), in ``lockstep`` timing unless ``--timing`` says otherwise. On
the wall clock the suite measures the gaps between its calls and skips, with a warning, a
"no bite" check whose gaps reached the timeout (a stalled test), instead of asserting on
jitter.
"""
