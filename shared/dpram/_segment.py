"""The segment file: create (and own its removal) or attach; stale segments; clean-up.

``/dev/shm/spm-<instance>`` (mode 0600) and its doorbell ``spm-<instance>.bell`` are opened
with os.open and mmap, not multiprocessing.shared_memory: on Python 3.11 that module's
resource tracker unlinks a segment when any process that merely attached exits (cpython
issue 82300). Here only the creator unlinks, in ``close``, or a supervisor through ``reap``
when the creator was killed.

A segment is live while a side recorded in it has a running PID and a heartbeat younger than
the timeout; a segment with no live side (PIDs gone, or heartbeats dead: a reused PID or a
hung process) is stale: ``create`` replaces it, ``attach`` refuses it, ``reap`` removes it.
"""

from __future__ import annotations

import mmap
import os
import platform
import pwd
import stat
import time

from shared.clock import now_ns
from shared.dpram._doorbell import make_bell
from shared.dpram._map import (
    FLAG_CRC32,
    HEADER,
    HEARTBEAT_NS,
    PID,
    PID_MAX,
    SIDE,
    Side,
    header_map,
    header_problem,
    new_header,
    read_header,
    resolve_checksum,
    segment_map,
)
from shared.errors import StartupError

SHM_DIR = "/dev/shm"
PREFIX = "spm-"


def segment_path(instance: str, shm_dir: str = SHM_DIR) -> str:
    """Where the segment of ``instance`` lives (the bell is this path + '.bell')."""
    return os.path.join(shm_dir, PREFIX + instance)


def pid_alive(pid: int) -> bool:
    """Whether a process with this PID exists (one we may not signal counts as existing).
    Any int is answered, never raised on: a PID outside 1..PID_MAX (a word of a corrupt
    segment: os.kill would raise OverflowError beyond a C int) is no process."""
    if not 0 < pid <= PID_MAX:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:       # EPERM: it exists, owned by another user
        return True
    return True


def owner_problem(path: str, st: os.stat_result) -> str | None:
    """Why a segment file with stat ``st`` is not ours to use or remove (another uid owns
    it, or it is not a regular file), or None. Both sides check it before mapping: root's
    PC must not drive a DSP of user nobody's, nor a user remove root's stale segment."""
    if not stat.S_ISREG(st.st_mode):
        return f"not a regular file (mode {stat.filemode(st.st_mode)})"
    uid = os.geteuid()
    if st.st_uid != uid:
        return (f"owned by {_user(st.st_uid)}, expected {_user(uid)} (this process's user); "
                f"a segment of another user is neither used nor removed")
    return None


def _user(uid: int) -> str:
    try:
        return f"uid {uid} ({pwd.getpwuid(uid).pw_name})"
    except KeyError:
        return f"uid {uid}"


def _open_segment(path: str, flags: int) -> int:
    """os.open of a segment that exists; a PermissionError becomes a StartupError naming the
    path and its owner (FileNotFoundError is the caller's)."""
    try:
        return os.open(path, flags | os.O_CLOEXEC | os.O_NONBLOCK)   # a FIFO never blocks it
    except PermissionError:
        raise _denied(path, "refused") from None


def _unlink(path: str) -> None:
    """Remove ``path`` if it exists; a PermissionError (another user's file in the sticky
    /dev/shm) becomes a StartupError naming it and its owner."""
    try:
        os.unlink(path)
    except FileNotFoundError:
        pass
    except PermissionError:
        raise _denied(path, "not removed") from None


def _denied(path: str, what: str) -> StartupError:
    try:
        owner = _user(os.stat(path).st_uid)
    except OSError:
        owner = "a user this process cannot see"
    return StartupError(f"dual-port RAM {path}: permission denied (owned by {owner}, this "
                        f"process is {_user(os.geteuid())}); {what}")


def side_words(buf: memoryview, m, side: Side) -> memoryview:
    """The int64 words of ``side`` (indexed by shared.dpram._map.PID, HEARTBEAT, ...)."""
    at = m.sides[side]
    return buf[at:at + SIDE.itemsize].cast("q")


def side_liveness(buf: memoryview, m, side: Side, now_ns: int,
                  timeout_ns: int) -> tuple[int, str]:
    """(the side's PID if it is live, else 0; what the side is: 'pc: PID 12 gone', ...)."""
    with side_words(buf, m, side) as words:
        pid, age_ns = words[PID], now_ns - words[HEARTBEAT_NS]
    name = side.name.lower()
    if pid == 0:
        return 0, f"{name}: none"
    if not pid_alive(pid):
        return 0, f"{name}: PID {pid} gone"
    if age_ns > timeout_ns:
        return 0, f"{name}: PID {pid} heartbeat {age_ns / 1e9:.3g} s old"
    return pid, f"{name}: PID {pid} live"


def liveness(buf: memoryview, m, now_ns: int, timeout_ns: int) -> tuple[int, str]:
    """(PID of a live side or 0, what each side is) of a valid segment."""
    found = [side_liveness(buf, m, side, now_ns, timeout_ns) for side in Side]
    live = next((pid for pid, _ in found if pid), 0)
    return live, "; ".join(why for _, why in found)


class Segment:
    """An open mapping of a segment, held by one side. ``buf`` is its memoryview; ``map``
    its SegmentMap; ``side`` the side this process plays (its PID is in that side's words
    until ``close``); ``owner`` whether this process created it (and so removes it on
    ``close``); ``replaced`` what stale segment ``create`` replaced, if any; ``checksum``
    whether payloads carry a crc32 (the creator's choice, in the header's flags)."""

    def __init__(self, path: str, fd: int, size: int, side: Side, owner: bool,
                 replaced: str | None):
        self.path, self.bell_path = path, path + ".bell"
        self.side, self.owner, self.replaced = side, owner, replaced
        self._fd = fd
        self._inode = os.fstat(fd).st_ino
        self._bell_inode = None
        self._mm = mmap.mmap(fd, size)
        self.buf = memoryview(self._mm)
        h = read_header(self.buf)
        self.map = header_map(h)
        self.checksum = bool(int(h["flags"]) & FLAG_CRC32)
        self.closed = False

    def _claim(self) -> None:
        with side_words(self.buf, self.map, self.side) as words:
            words[HEARTBEAT_NS] = now_ns()
            words[PID] = os.getpid()

    @classmethod
    def create(cls, instance: str, side: Side, fifo_capacity: int, telemetry_capacity: int,
               timeout_ns: int, checksum: str = "auto", shm_dir: str = SHM_DIR) -> Segment:
        """Create the segment (zeroed, header written, magic last) and its bell, as ``side``;
        replace a stale one; raise StartupError naming the PID if a live one holds the name,
        or saying what is wrong with an unreadable one. ``checksum``: 'auto', 'on', 'off'."""
        path = segment_path(instance, shm_dir)
        m = segment_map(fifo_capacity, telemetry_capacity)
        replaced = None
        for _ in range(2):  # a second try only after removing a stale segment
            try:
                fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_EXCL | os.O_CLOEXEC, 0o600)
                break
            except FileExistsError:
                replaced = _remove_if_stale(path, timeout_ns, refuse=True)
            except PermissionError:
                raise StartupError(f"dual-port RAM {path}: permission denied creating it in "
                                   f"{shm_dir} (this process is {_user(os.geteuid())})") from None
        else:
            raise StartupError(f"dual-port RAM {path}: still there after removing a stale "
                               f"segment (another process is creating it)")
        try:
            os.fchmod(fd, 0o600)
            os.ftruncate(fd, m.segment_bytes)
            flags = FLAG_CRC32 if resolve_checksum(checksum, platform.machine()) else 0
            header = new_header(m, instance, os.getpid(), now_ns(), flags).tobytes()
            os.pwrite(fd, header[8:], 8)
            seg = cls(path, fd, m.segment_bytes, side, True, replaced)
        except BaseException:
            os.close(fd)
            os.unlink(path)
            raise
        seg._claim()
        try:
            _unlink(seg.bell_path)  # a stale segment's bell
            make_bell(seg.bell_path)
            seg._bell_inode = os.stat(seg.bell_path).st_ino
        except BaseException:
            seg.close()
            raise
        # The magic last: a peer that reads 0 knows the segment (and its bell) is not ready.
        os.pwrite(fd, header[:8], 0)
        return seg

    @classmethod
    def attach(cls, instance: str, side: Side, timeout_ns: int,
               shm_dir: str = SHM_DIR) -> Segment:
        """Map an existing segment as ``side``; raise StartupError if it is missing,
        unreadable (saying what is wrong with its header), stale (naming its dead sides) or
        if ``side`` is held by another live process (naming its PID)."""
        path = segment_path(instance, shm_dir)
        try:
            fd = _open_segment(path, os.O_RDWR)
        except FileNotFoundError:
            raise StartupError(f"dual-port RAM {path}: not found (start the side that "
                               f"creates it first)") from None
        try:
            st = os.fstat(fd)
            size = st.st_size
            problem = owner_problem(path, st) or _problem_of(fd, size)
            if problem:
                raise StartupError(f"dual-port RAM {path}: {problem}; refused")
            seg = cls(path, fd, size, side, False, None)
        except BaseException:
            os.close(fd)
            raise
        now = now_ns()
        live, why = liveness(seg.buf, seg.map, now, timeout_ns)
        holder, _ = side_liveness(seg.buf, seg.map, side, now, timeout_ns)
        if not live or (holder and holder != os.getpid()):
            seg.side = None  # not ours: close must not clear it
            seg.close()
            if not live:
                raise StartupError(f"dual-port RAM {path}: stale ({why}); refused")
            raise StartupError(f"dual-port RAM {path}: the {side.name.lower()} side is held "
                               f"by PID {holder}; a second one is refused")
        seg._claim()
        return seg

    def close(self) -> None:
        """Unmap; the creator also removes the segment and its bell. Safe to call twice,
        and with views of ``buf`` still alive elsewhere (the mapping then goes with the last
        of them: mmap's close would raise BufferError, which is not the caller's problem)."""
        if self.closed:
            return
        self.closed = True
        if self.side is not None:
            with side_words(self.buf, self.map, self.side) as words:
                words[PID] = 0  # this side has gone (a peer sees it at once)
        if self.owner:
            # Only what this process made: a supervisor may have replaced it meanwhile.
            for p, inode in ((self.path, self._inode), (self.bell_path, self._bell_inode)):
                try:
                    if os.stat(p).st_ino == inode:
                        os.unlink(p)
                except FileNotFoundError:
                    pass
        try:
            self.buf.release()
            self._mm.close()
        except BufferError:
            pass
        os.close(self._fd)


def _problem_of(fd: int, size: int) -> str | None:
    if size < HEADER.itemsize:
        return header_problem(b"", size)
    with mmap.mmap(fd, size, prot=mmap.PROT_READ) as mm:
        with memoryview(mm) as view:
            return header_problem(view, size)


def _remove_if_stale(path: str, timeout_ns: int, refuse: bool) -> str | None:
    """Remove the segment at ``path`` (and its bell) if stale; return what was removed.
    A live one raises StartupError naming its PID (``refuse``) or returns None."""
    try:
        fd = _open_segment(path, os.O_RDONLY)
    except FileNotFoundError:
        return None
    try:
        st = os.fstat(fd)
        owner = owner_problem(path, st)
        if owner:
            raise StartupError(f"dual-port RAM {path}: exists and is {owner}; not replaced")
        problem = _problem_of(fd, st.st_size)
        age_s = time.time() - st.st_mtime
        if problem and problem.startswith("not initialised") and age_s > timeout_ns * 1e-9:
            # Its creator died between creating it and writing the magic.
            return _unlink_inspected(path, st, f"{problem[:15]} for {age_s:.3g} s")
        if problem:
            raise StartupError(f"dual-port RAM {path}: exists and {problem}; not replaced "
                               f"(remove it by hand if no emulator uses it)")
        with mmap.mmap(fd, st.st_size, prot=mmap.PROT_READ) as mm, memoryview(mm) as buf:
            m = header_map(read_header(buf))
            live, why = liveness(buf, m, now_ns(), timeout_ns)
        if live:
            if not refuse:
                return None
            raise StartupError(f"dual-port RAM {path}: in use by PID {live} ({why}); a "
                               f"second instance needs another [dpram] instance name")
        return _unlink_inspected(path, st, why)
    finally:
        os.close(fd)


def _unlink_inspected(path: str, st: os.stat_result, why: str) -> str | None:
    """Remove the segment we inspected (and its bell), not one created since by another."""
    if not (stat.S_ISREG(st.st_mode) and os.stat(path).st_ino == st.st_ino):
        return None
    _unlink(path)
    _unlink(path + ".bell")
    return f"stale segment {path} removed ({why})"


def reap(instance: str, timeout_ns: int, shm_dir: str = SHM_DIR) -> str | None:
    """The supervisor's clean-up: remove ``instance``'s segment if it is stale (its creator
    was killed); returns what was removed, or None (absent, or live and left alone).
    Call it after reaping the child (waitpid): a zombie's PID still exists, so until then
    only its dead heartbeat, after the timeout, makes the segment stale. Raises
    StartupError for a segment it cannot read (it never removes what it cannot identify)."""
    return _remove_if_stale(segment_path(instance, shm_dir), timeout_ns, refuse=False)
