"""The terminal of every command: rich consoles that never read user text as markup and that
treat a closed pipe as the reader's choice, not an error.

Markup is off (``markup=False``): paths, config values, units such as ``[s]`` and any text
a user supplied are shown as they are, never parsed as rich tags (``[/]`` would raise,
``[red]`` would vanish). The commands' own colours are styles on ``rich.text.Text`` objects.
"""

from __future__ import annotations

import sys

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn
from rich.text import Text


class CliConsole(Console):
    """A Console with markup and auto-highlighting off whose broken pipe is BrokenPipeError.

    rich's own reaction to a broken pipe is SystemExit(1), the exit code of "violation found";
    raising BrokenPipeError instead lets ``spm``'s main turn it into exit 0 (``spm check
    paper | head``)."""

    def __init__(self, **kwargs):
        kwargs.setdefault("markup", False)
        kwargs.setdefault("highlight", False)
        super().__init__(**kwargs)

    def on_broken_pipe(self) -> None:
        self.quiet = True
        raise BrokenPipeError


def stdout_console() -> CliConsole:
    return CliConsole()


def stderr_console() -> CliConsole:
    """Messages, one line each whatever the terminal's width (so that grep finds them)."""
    return CliConsole(file=sys.stderr, soft_wrap=True)


def styled(text: str, style: str) -> Text:
    """``text`` (shown as it is) in ``style``, e.g. styled("VIOLATED", "red")."""
    return Text(text, style=style)


class ProgressBar:
    """``with ProgressBar(console, label) as bar:`` a long job's ``progress(done, total)``
    callback: a transient bar on ``console``, only when it is a terminal and the job has at
    least ``min_total`` steps. Redrawn at each call (no refresh thread of rich's, which would
    take turns with the job)."""

    def __init__(self, console: Console, label: str, min_total: int = 0) -> None:
        self._console, self._label, self._min_total = console, label, min_total
        self._progress: Progress | None = None
        self._task = None

    def __call__(self, done: int, total: int) -> None:
        if self._progress is None:
            if total < self._min_total or not self._console.is_terminal:
                return
            self._progress = Progress(TextColumn(self._label), BarColumn(),
                                      MofNCompleteColumn(), TimeRemainingColumn(),
                                      console=self._console, transient=True,
                                      auto_refresh=False)
            self._progress.start()
            self._task = self._progress.add_task(self._label, total=total)
        self._progress.update(self._task, completed=done, total=total, refresh=True)

    def __enter__(self) -> ProgressBar:
        return self

    def __exit__(self, *exc) -> None:
        if self._progress is not None:
            self._progress.stop()
