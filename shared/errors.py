"""One root exception for the project, with subclasses by phase.

Each subclass is also the matching builtin, so callers that know nothing of the project can
still catch ``ValueError`` or ``RuntimeError``. Messages name the item, what was found and
what was expected. The 1 ms path never raises these: it returns a status or latches a fault.
"""

from __future__ import annotations

from dataclasses import dataclass


class SpmError(Exception):
    """Root of every exception the project raises on purpose."""


@dataclass(frozen=True)
class Problem:
    """One thing wrong with an input: which item, what was found, what was expected."""

    key: str
    found: str
    expected: str

    def __str__(self) -> str:
        return f"{self.key}: found {self.found}, expected {self.expected}"


class ConfigError(SpmError, ValueError):
    """A configuration (file, override or generated machine) that cannot be used.

    ``problems`` lists every problem found, not only the first, so that one run of
    ``spm config show`` shows the user all there is to fix.
    """

    def __init__(self, problems: list[Problem], source: str = "configuration"):
        self.problems = list(problems)
        self.source = source
        lines = [f"{source}: {len(self.problems)} problem(s)"]
        lines += [f"  {p}" for p in self.problems]
        super().__init__("\n".join(lines))


class StartupError(SpmError, RuntimeError):
    """Something needed to start (a backend, a segment, a process) is missing or failed."""


class OperationError(SpmError, RuntimeError):
    """A failure while running, outside the 1 ms path."""


class SpmTimeoutError(SpmError, TimeoutError):
    """A bounded wait ran out."""
