"""Files that appear whole or not at all: written beside their name, then renamed over it.

A reader (another process, a user's script, the next run) never sees half a file, and a
failure leaves the old file, if any, as it was. The one definition for the run folder's JSON
and TOML, the CSV files the commands write and the DSP's timing summary.

Only a regular file (or a new name) is replaced: a rename over a device would turn it into
a file (as root, ``-o /dev/null`` once replaced /dev/null for every process of the machine).
A character or block device or a FIFO is written as it is, ``-`` is standard output, and a
directory or a socket is refused. A symbolic link is followed: the file it names is
replaced, the link stays. Every OSError names the path the caller gave.
"""

from __future__ import annotations

import errno
import os
import stat
import sys
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TextIO


@contextmanager
def replaced_atomically(path: str | os.PathLike[str], newline: str | None = None
                        ) -> Iterator[TextIO]:
    """A text file (UTF-8) to write ``path``'s new contents into: for a regular file or a
    new name, a temporary beside it, renamed over ``path`` when the block ends cleanly,
    removed when it raises; for ``-``, standard output; for a device or a FIFO, the path
    itself, opened for writing (it is not a file to replace). A directory or a socket is
    refused (OSError) before anything is written. A new file gets the mode a plain ``open``
    would give it (the old file's, else 0666 less the umask: not mkstemp's 0600, which would
    hide it from its other users). An OSError (a full disk, a device that refuses) names
    ``path``, never the temporary."""
    if str(path) == "-":
        yield sys.stdout
        return
    target = Path(os.path.realpath(path))    # a link's file is replaced, the link stays
    kind = _kind(path)
    if kind == "stream":
        with _named(path):
            with open(path, "w", encoding="utf-8", newline=newline) as f:
                yield f
        return
    with _named(path):
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".part",
                                   dir=target.parent)
    try:
        with _named(path):
            with os.fdopen(fd, "w", encoding="utf-8", newline=newline) as f:
                yield f
            os.chmod(tmp, _plain_mode(target))
            os.replace(tmp, target)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def _kind(path: str | os.PathLike[str]) -> str:
    """"file" (a regular file or no file yet: replace it) or "stream" (a character or
    block device or a FIFO: write it as it is); OSError for a directory or a socket."""
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        return "file"
    except OSError as exc:
        raise OSError(exc.errno, exc.strerror, os.fspath(path)) from None
    if stat.S_ISREG(mode):
        return "file"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode) or stat.S_ISFIFO(mode):
        return "stream"
    if stat.S_ISDIR(mode):
        raise IsADirectoryError(errno.EISDIR, "a directory, expected a file, a device or a "
                                "FIFO to write", os.fspath(path))
    raise OSError(errno.EINVAL, "a socket (or another special file), expected a file, a "
                  "device or a FIFO to write", os.fspath(path))


@contextmanager
def _named(path: str | os.PathLike[str]) -> Iterator[None]:
    """An OSError inside that names no file (a write's: a full disk) or the temporary (a
    file the user never gave) names ``path`` instead; one naming another file is the
    caller's, as it is."""
    try:
        yield
    except OSError as exc:
        name = exc.filename
        if exc.errno is None or not (name is None or Path(name).name.endswith(".part")):
            raise
        raise OSError(exc.errno, exc.strerror, os.fspath(path)) from None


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
