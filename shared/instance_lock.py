"""The instance lock: one DSP per ``[dpram] instance``, taken before anything slow.

``/dev/shm/spm-<instance>.lock`` holds an exclusive ``flock`` and the holder's PID for as
long as its DSP process lives. The DSP takes it first thing (before it compiles kernels,
homes the board or even creates the segment), so a second DSP is refused at once, naming the
first's PID, also while the first is still compiling (its segment's heartbeat is not yet
beating then, and the segment alone would look stale). The kernel drops a flock with the
last descriptor: a killed holder never keeps an instance taken. Its file may stay behind;
the next holder takes it over, and ``reap_lock`` (a launcher's clean-up) removes it.

The file is locked, then checked to still be the one at the path (a holder that was
removing it meanwhile): the lock is held on the path's file or taken again.
"""

from __future__ import annotations

import fcntl
import os

from shared.dpram import segment_path
from shared.errors import StartupError

SUFFIX = ".lock"
_TRIES = 5


def lock_path(instance: str, shm_dir: str = "/dev/shm") -> str:
    """The lock file of ``instance`` (beside its segment)."""
    return segment_path(instance, shm_dir) + SUFFIX


def _holder(fd: int) -> str:
    try:
        text = os.pread(fd, 32, 0).decode(errors="replace").strip()
    except OSError:
        text = ""
    return f"PID {text}" if text.isdigit() else "another process"


class InstanceLock:
    """The held lock of one instance; ``release()`` (idempotent) removes it."""

    def __init__(self, path: str, fd: int):
        self.path, self._fd = path, fd

    @classmethod
    def take(cls, instance: str, shm_dir: str = "/dev/shm") -> InstanceLock:
        """Take the lock of ``instance`` or raise StartupError naming its holder, at once
        (never waits)."""
        path = lock_path(instance, shm_dir)
        for _ in range(_TRIES):
            fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o600)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                who = _holder(fd)
                os.close(fd)
                raise StartupError(f"instance {instance!r}: in use by {who} (a DSP starting "
                                   f"or running; {path}); a second one is refused") from None
            except BaseException:
                os.close(fd)
                raise
            try:
                same = os.fstat(fd).st_ino == os.stat(path).st_ino
            except FileNotFoundError:
                same = False
            if same:
                os.ftruncate(fd, 0)
                os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
                return cls(path, fd)
            os.close(fd)                 # removed by its last holder meanwhile: again
        raise StartupError(f"instance {instance!r}: {path} kept changing under "
                           f"{_TRIES} attempts to lock it")

    def release(self) -> None:
        if self._fd < 0:
            return
        try:
            if os.stat(self.path).st_ino == os.fstat(self._fd).st_ino:
                os.unlink(self.path)      # ours still: remove it, then let it go
        except FileNotFoundError:
            pass
        os.close(self._fd)
        self._fd = -1


def reap_lock(instance: str, shm_dir: str = "/dev/shm") -> bool:
    """Remove the lock file a killed holder left (never a held one); True if removed."""
    if not os.path.exists(lock_path(instance, shm_dir)):
        return False
    try:
        lock = InstanceLock.take(instance, shm_dir)
    except (StartupError, FileNotFoundError, PermissionError):
        return False
    lock.release()
    return True
