"""The board conformance suite (hal.conformance.suite) against --board, or sim and loopback."""

from hal.conformance.suite import *  # noqa: F401,F403
