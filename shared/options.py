"""Numeric command-line options, each declared once: its flag, unit, range and meaning.

A number typed on a command line is judged as a configuration value is (``shared.config``'s
``Spec``: a number, finite, within its bounds, in its unit), and a bad one is refused before
anything runs in the configuration's own words, through argparse (usage, then one line, exit
2)::

    spm run: error: argument --duration: found 'nan', expected a number > 0 and <= 1e+07 [s]
    (finite)

Every command that takes an option takes the one :class:`NumberOption` that defines it, so
its name, unit and range agree across commands; a bound that depends on the run (at most the
trajectory's span, at least a servo period) is the command's to check once it knows them,
with :meth:`NumberOption.problem`'s format.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass

from shared.config._schema import Spec, check_value
from shared.errors import Problem

# Ten million seconds (116 days): longer than any soak, far from a float's overflow.
DURATION_MAX_S = 1e7


@dataclass(frozen=True)
class NumberOption:
    """``flag`` takes a number (an integer if ``integer``) that ``spec`` allows; ``spec.doc``
    is its meaning (the start of its help), ``spec.unit`` its unit; ``aliases`` are older
    spellings, accepted and not shown."""

    flag: str
    spec: Spec
    metavar: str = "N"
    integer: bool = False
    aliases: tuple[str, ...] = ()

    @property
    def kind(self) -> type:
        return int if self.integer else float

    def expected(self) -> str:
        """What the option takes, e.g. 'a number > 0 and <= 1e+07 [s]'."""
        return self.spec.expected("an integer" if self.integer else "a number")

    def parse(self, text: str) -> float | int:
        """The value of ``text``, or argparse.ArgumentTypeError saying what was found and
        what is expected (argparse prefixes the flag)."""
        value, problem = self._check(text)
        if problem is not None:
            raise argparse.ArgumentTypeError(f"found {problem.found}, expected "
                                             f"{problem.expected}")
        return value

    def _check(self, text: str) -> tuple[float | int | None, Problem | None]:
        try:
            number = int(text) if self.integer else float(text)
        except ValueError:
            return None, Problem(self.flag, repr(text), self.expected())
        value, problem = check_value(self.kind, number, self.spec, self.flag)
        if problem is not None:     # as typed: '1e400', not the inf it became
            problem = Problem(self.flag, repr(text), problem.expected)
        return value, problem

    def add_to(self, parser, default=None, dest: str | None = None, help: str | None = None
               ) -> None:
        """Add ``flag`` (and its hidden aliases) to ``parser`` (a parser or a group); the
        help is ``help`` or the meaning, then the unit and the default."""
        text = help or self.spec.doc
        unit = f" [{self.spec.unit}]" if self.spec.unit else ""
        shown = "" if default is None or "default" in text else f"; default {default:g}"
        kwargs = {"type": self.parse, "metavar": self.metavar}
        if dest is not None:
            kwargs["dest"] = dest
        action = parser.add_argument(self.flag, default=default, help=f"{text}{unit}{shown}",
                                     **kwargs)
        for alias in self.aliases:      # deprecated spellings: same value, not in --help
            parser.add_argument(alias, dest=action.dest, default=argparse.SUPPRESS,
                                help=argparse.SUPPRESS, **{k: v for k, v in kwargs.items()
                                                           if k != "dest"})

    def problem(self, value: float, expected: str) -> Problem:
        """A Problem of a value that passed the static range but not a bound of the run."""
        unit = f" {self.spec.unit}" if self.spec.unit else ""
        return Problem(self.flag, f"{value!r}{unit}", expected)
