"""A software DAC watchdog and the board's free-running timer, on the caller's ``t_ns``.

For drivers whose board lacks either (and for the built-in ``sim`` and ``loopback`` boards):
the port refreshes the watchdog on every write and asks it, on every call, whether it has
expired; when it has, the port forces its outputs to 0 V, drops the enables and bites it,
which latches until ``reset``. No clock is read: time comes with each call.

``timer_ticks`` is the timer's rule as a plain function of integers: BoardTimer runs it in
Python and the loopback board's compiled model (hal._loopback_kernels) compiles this same
function.
"""

from __future__ import annotations

from hal._port import TIMER_BITS

NEVER_NS = (1 << 63) - 1    # SoftwareWatchdog.expires_ns while it cannot expire (callers' t_ns
# stay below it: 292 years of nanoseconds)


class SoftwareWatchdog:
    """Expires ``timeout_ns`` after the last refresh; a bite latches until ``reset``.

    Disarmed until the first ``refresh`` (a board that has never been written keeps its
    outputs at 0 V anyway). The deadline is exclusive: a call landing exactly on it finds the
    watchdog expired, so a write exactly one timeout after the last one comes too late.

    ``expires_ns``: the first ``t_ns`` at which ``expired`` is True - the deadline while
    armed and not bitten, else NEVER_NS; kept by ``refresh``, ``bite`` and ``reset``, so that
    a port's every-cycle check is the one comparison ``t_ns >= dog.expires_ns`` (the same as
    ``dog.expired(t_ns)``, without the call).
    """

    __slots__ = ("timeout_ns", "deadline_ns", "armed", "bitten", "expires_ns")

    def __init__(self, timeout_ns: int):
        if timeout_ns <= 0:
            raise ValueError(f"SoftwareWatchdog: found timeout_ns = {timeout_ns}, expected > 0")
        self.timeout_ns = int(timeout_ns)
        self.deadline_ns = 0        # caller's time at which it expires, once armed
        self.armed = False
        self.bitten = False
        self.expires_ns = NEVER_NS

    def refresh(self, t_ns: int) -> bool:
        """A write at ``t_ns``: the deadline moves to ``t_ns + timeout_ns``. False (and no
        effect) once bitten. Call ``expired`` first: a late write must not revive it."""
        if self.bitten:
            return False
        self.armed = True
        self.deadline_ns = self.expires_ns = t_ns + self.timeout_ns
        return True

    def expired(self, t_ns: int) -> bool:
        """True if armed, not yet bitten, and ``t_ns`` has reached the deadline."""
        return t_ns >= self.expires_ns

    def bite(self) -> None:
        """Latch the bite (the port zeroes its outputs): refreshes are ignored until reset."""
        self.bitten = True
        self.expires_ns = NEVER_NS

    def reset(self) -> None:
        """Clear a bite and disarm: the next refresh arms it again."""
        self.bitten = False
        self.armed = False
        self.expires_ns = NEVER_NS

    def run_until(self, t_ns: int, advance, on_bite) -> None:
        """Bring a board's model to ``t_ns`` under this watchdog: when it expires on the
        way, the bite lands at its deadline, not at this call - ``advance(deadline_ns)``,
        bite, ``on_bite()`` (the port zeroes its outputs) - then ``advance(t_ns)``.
        ``advance(t_ns)`` moves the model to the caller's time (a no-op for a port whose model
        does not follow time). The one definition for hal.loopback and hal.sim."""
        if t_ns >= self.expires_ns:
            advance(self.deadline_ns)
            self.bite()
            on_bite()
        advance(t_ns)


class BoardTimer:
    """A free-running ``bits``-bit counter at ``hz``, read at the caller's ``t_ns``."""

    __slots__ = ("hz", "mask")

    def __init__(self, hz: int, bits: int = TIMER_BITS):
        if hz <= 0 or bits <= 0:
            raise ValueError(f"BoardTimer: found hz = {hz}, bits = {bits}, expected both > 0")
        self.hz = int(hz)
        self.mask = (1 << bits) - 1

    def ticks(self, t_ns: int) -> int:
        """The counter at ``t_ns``: whole ticks since t = 0, modulo 2^bits."""
        return timer_ticks(t_ns, self.hz, self.mask)


def timer_ticks(t_ns: int, hz: int, mask: int) -> int:
    """Whole ticks of a ``hz`` counter since t = 0 at ``t_ns``, ``& mask`` (2^bits - 1):
    floor(t_ns * hz / 1e9) split at whole seconds, so that compiled in int64 it stays exact
    for any t_ns and hz <= 9.2e9: ``rest * hz`` < 2^63, and ``seconds * hz`` may wrap but
    only its low bits reach the mask."""
    seconds = t_ns // 1_000_000_000
    rest = t_ns - seconds * 1_000_000_000          # 0 <= rest < 1e9 (floor division)
    return (seconds * hz + rest * hz // 1_000_000_000) & mask
