"""Resident memory, open descriptors and CPU time of the soak's two processes (psutil), and
the verdict on their growth."""

from __future__ import annotations

import ctypes
import ctypes.util
import os

import numpy as np

# The verdict "no growth": after the first minute (imports, caches, the first repetition's
# allocations), RSS rises by at most this much an hour (and at least this much is allowed).
SETTLE_S = 60.0
RSS_MB_PER_HOUR = 2.0


class _MallInfo2(ctypes.Structure):
    # glibc's struct mallinfo2 (2.33+): size_t fields, in bytes (malloc.h).
    _fields_ = [(name, ctypes.c_size_t) for name in (
        "arena", "ordblks", "smblks", "hblks", "hblkhd", "usmblks", "fsmblks", "uordblks",
        "fordblks", "keepcost")]


def _mallinfo2():
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        fn = libc.mallinfo2
    except (OSError, AttributeError):     # not glibc, or older than 2.33
        return None
    fn.restype, fn.argtypes = _MallInfo2, []
    return fn


_MALLINFO2 = _mallinfo2()


def heap_in_use_b() -> int:
    """Bytes this process's C allocator (glibc malloc, all arenas) has handed out and not
    had back: chunks in use (``uordblks``) plus mmapped ones (``hblkhd``); -1 where glibc's
    mallinfo2 is absent. Against the RSS it tells a leak (this rises too) from memory the
    allocator keeps for reuse after a free (only the RSS rises: its arenas, fragmentation)."""
    if _MALLINFO2 is None:
        return -1
    m = _MALLINFO2()
    return int(m.uordblks + m.hblkhd)


class Sampler:
    """``sample()`` -> {dsp_rss_b, pc_rss_b, dsp_fds, pc_fds, dsp_cpu_s, pc_cpu_s, pc_heap_b}
    of the DSP process ``dsp_pid`` (its fields -1 once it is gone) and this process
    (``pc_heap_b``: :func:`heap_in_use_b`). About 0.1 ms."""

    def __init__(self, dsp_pid: int | None):
        import psutil

        self._psutil = psutil
        self._pc = psutil.Process(os.getpid())
        self._dsp = psutil.Process(dsp_pid) if dsp_pid else None

    def _one(self, proc, prefix: str) -> dict:
        try:
            with proc.oneshot():
                cpu = proc.cpu_times()
                return {f"{prefix}_rss_b": proc.memory_info().rss,
                        f"{prefix}_fds": proc.num_fds(),
                        f"{prefix}_cpu_s": cpu.user + cpu.system}
        except (self._psutil.Error, AttributeError):
            return {}

    def sample(self) -> dict:
        out = self._one(self._pc, "pc")
        out["pc_heap_b"] = heap_in_use_b()
        if self._dsp is not None:
            out.update(self._one(self._dsp, "dsp"))
        return out


def growth(t_s: np.ndarray, values: np.ndarray, settle_s: float = SETTLE_S) -> dict | None:
    """How ``values`` (n,) sampled at ``t_s`` (n,) s grew after ``settle_s``: the first
    value after it, the largest, the last, the least-squares slope per hour, and the rise:
    the lowest of the last quarter of the samples minus the lowest of the first; None
    with fewer than two samples after it (negative values: not sampled).

    Why the lows: the samples fall at any phase of a repetition (a PC host's sockets and
    buffers are there during one and gone in the floor block after it), so the first and
    the largest sample differ by what one repetition holds; a leak raises every sample,
    the lows with them."""
    ok = (t_s >= settle_s) & (values >= 0)
    t, v = t_s[ok], values[ok].astype(float)
    if len(t) < 2:
        return None
    slope = float(np.polyfit(t, v, 1)[0]) * 3600.0 if np.ptp(t) > 0 else 0.0
    q = max(1, len(v) // 4)
    low_early, low_late = float(v[:q].min()), float(v[-q:].min())
    return {"samples": int(len(t)), "from_s": float(t[0]), "to_s": float(t[-1]),
            "first": float(v[0]), "max": float(v.max()), "last": float(v[-1]),
            "low_early": low_early, "low_late": low_late, "rise": low_late - low_early,
            "slope_per_hour": slope}


def rss_verdict(g: dict | None) -> dict:
    """"no growth" if the RSS rose by at most RSS_MB_PER_HOUR an hour after the first
    minute (at least that much allowed for a shorter soak): the rise of the lows,
    :func:`growth`'s ``g``."""
    if g is None:
        return {"verdict": "not measured (the soak was shorter than its first minute)"}
    hours = max(1.0, (g["to_s"] - g["from_s"]) / 3600.0)
    allowed_b = RSS_MB_PER_HOUR * 2**20 * hours
    ok = g["rise"] <= allowed_b
    return {"verdict": "no growth" if ok else "GROWTH", "rise_mb": g["rise"] / 2**20,
            "allowed_mb": allowed_b / 2**20, "slope_mb_per_hour": g["slope_per_hour"] / 2**20}


def fd_verdict(g: dict | None) -> dict:
    """"no growth" if no descriptor was left open after the first minute: the later
    last quarter's low no higher than the first's (:func:`growth`)."""
    if g is None:
        return {"verdict": "not measured (the soak was shorter than its first minute)"}
    return {"verdict": "no growth" if g["rise"] <= 0 else "GROWTH",
            "first": int(g["first"]), "max": int(g["max"]), "last": int(g["last"]),
            "low_early": int(g["low_early"]), "low_late": int(g["low_late"])}
