"""Settings of the DSP's servo loop (``[dsp]``) and the rules that tie other sections to them."""

from __future__ import annotations

from dataclasses import dataclass

from shared.clock import seconds_to_ns
from shared.config._schema import param
from shared.errors import Problem

# The watchdog's deadline is exclusive: a write landing exactly on it finds the watchdog
# bitten (hal.SoftwareWatchdog). With timeout == period, a perfectly periodic loop would be
# bitten on every tick; two periods leave a whole period of lateness before the outputs drop.
WATCHDOG_MIN_PERIODS = 2


@dataclass(frozen=True, eq=False)
class DspConfig:
    """The DSP's 1 ms servo loop (the paper's sampling period)."""

    period_ns: int = param(1_000_000, "ns", "servo period: one read, law and write per period",
                           ge=100_000, le=100_000_000)


def watchdog_problems(dsp: DspConfig, timeout_s: float) -> list[Problem]:
    """``hal.watchdog.timeout_s`` must be at least WATCHDOG_MIN_PERIODS servo periods."""
    least_ns = WATCHDOG_MIN_PERIODS * dsp.period_ns
    if seconds_to_ns(timeout_s) >= least_ns:
        return []
    return [Problem("hal.watchdog.timeout_s", f"{timeout_s:g}",
                    f"at least {WATCHDOG_MIN_PERIODS} servo periods of dsp.period_ns = "
                    f"{dsp.period_ns} ns, i.e. >= {least_ns * 1e-9:g} s (a write exactly on the "
                    "deadline is too late, so timeout = period bites a punctual loop)")]
