"""The doorbell: the DPRAM's mailbox interrupt, a named FIFO beside the segment.

The DSP rings after it has written the feedback mailbox (one byte, non-blocking: a full pipe
means the bell is already ringing, which is fine); the PC waits on it with poll() and a
timeout instead of spinning a core, then drains it. A ring carries no data: the mailbox's
sequence counter says what is new, so a missed or merged ring is harmless, and a ring without
news is a spurious wake-up the PC's read reports as SAME.

Both ends open the FIFO read-write and non-blocking. Linux allows that on a FIFO; it means
neither open waits for the other side, a ring never fails for want of a reader (no ENXIO, no
SIGPIPE when the PC has gone) and the PC's poll never sees a hang-up when the DSP exits.
"""

from __future__ import annotations

import errno
import os
import select

_RING = b"\x01"
_DRAIN_BYTES = 4096


def make_bell(path: str) -> None:
    """Create the FIFO at ``path`` with mode 0600 (raises FileExistsError if it is there)."""
    os.mkfifo(path, 0o600)
    os.chmod(path, 0o600)   # whatever the umask did


class Doorbell:
    """One end of the bell at ``path``: ``ring()`` (DSP) and ``wait(timeout_ns)`` (PC)."""

    __slots__ = ("path", "_fd", "_poll", "_bufs", "rings", "wakes")

    def __init__(self, path: str):
        self.path = path
        self._fd = os.open(path, os.O_RDWR | os.O_NONBLOCK | os.O_CLOEXEC)
        self._poll = select.poll()
        self._poll.register(self._fd, select.POLLIN)
        self._bufs = [bytearray(_DRAIN_BYTES)]
        self.rings = 0
        self.wakes = 0

    def fileno(self) -> int:
        """The FIFO's descriptor (for a caller that polls several things at once)."""
        return self._fd

    def ring(self) -> bool:
        """Ring without ever blocking: True when a byte went in, False when the bell was
        already full of rings (EAGAIN) or is closed. Never raises."""
        try:
            os.write(self._fd, _RING)
        except OSError:
            # EAGAIN: 64 KiB of unanswered rings; EBADF: closed. Either way the PC learns
            # what is new from the sequence counters, not from the ring.
            return False
        self.rings += 1
        return True

    def wait(self, timeout_ns: int) -> bool:
        """Wait up to ``timeout_ns`` for a ring (0: just look); True if it rang, after taking
        every ring waiting (so one wake answers many rings). Never raises for a timeout."""
        timeout_ms = -(-max(timeout_ns, 0) // 1_000_000)
        try:
            if not self._poll.poll(timeout_ms):
                return False
            self.drain()
        except (OSError, ValueError):
            return False
        self.wakes += 1
        return True

    def drain(self) -> int:
        """Take every ring waiting, without waiting; returns the bytes taken."""
        taken = 0
        for _ in range(64):  # 64 x 4 KiB: more than a full pipe
            try:
                k = os.readv(self._fd, self._bufs)
            except BlockingIOError:
                break
            except OSError as e:
                if e.errno == errno.EINTR:
                    continue
                break
            taken += k
            if k < _DRAIN_BYTES:
                break
        return taken

    def close(self) -> None:
        """Close this end (the FIFO itself is removed by the segment's creator)."""
        if self._fd >= 0:
            try:
                self._poll.unregister(self._fd)
            except (KeyError, ValueError):
                pass
            os.close(self._fd)
            self._fd = -1
