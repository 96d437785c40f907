"""Files that appear whole or not at all: written beside their name, then renamed over it.

A reader (another process, a user's script, the next run) never sees half a file, and a
failure leaves the old file, if any, as it was. The one definition for the run folder's JSON
and TOML, the CSV files the commands write and the DSP's timing summary.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TextIO


@contextmanager
def replaced_atomically(path: str | os.PathLike[str], newline: str | None = None
                        ) -> Iterator[TextIO]:
    """A text file (UTF-8) to write ``path``'s new contents into: a temporary beside it,
    renamed over ``path`` when the block ends cleanly, removed when it raises. The file gets
    the mode a plain ``open`` would give it (the old file's, else 0666 less the umask: not
    mkstemp's 0600, which would hide it from its other users). An OSError names ``path``,
    not the temporary."""
    target = Path(path)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".part",
                                   dir=target.parent)
    except OSError as exc:
        raise OSError(exc.errno, exc.strerror, str(target)) from None
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline=newline) as f:
            yield f
        os.chmod(tmp, _plain_mode(target))
        os.replace(tmp, target)
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        if isinstance(exc, OSError) and exc.filename == tmp:
            raise OSError(exc.errno, exc.strerror, str(target)) from None
        raise


def write_text_atomically(path: str | os.PathLike[str], text: str) -> None:
    """``text`` at ``path``, whole or not at all (:func:`replaced_atomically`)."""
    with replaced_atomically(path) as f:
        f.write(text)


def _plain_mode(target: Path) -> int:
    """The mode a plain open() would give the file: the old file's, else 0666 less umask."""
    try:
        return target.stat().st_mode & 0o7777
    except OSError:
        return 0o666 & ~_umask()


def _umask() -> int:
    """The process's umask, read without changing it where Linux tells it (os.umask can
    only be read by setting it, which for a moment would be another thread's umask too)."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    umask = os.umask(0)
    os.umask(umask)
    return umask
