"""Time the VM's host took from this machine's CPUs ("steal"), read from /proc/stat.

On a virtual machine the hypervisor can take a vCPU away while the guest wants it (a busy
host, or the VM's CPU quota spent): the guest's clock goes on and nothing of the guest runs
on that vCPU meanwhile. Linux counts that time per CPU as *steal* (the 8th number of a
``cpuN`` line of /proc/stat, in USER_HZ ticks). Measured on this project's 2-vCPU VMs:
gaps of 100-106 ms of a SCHED_FIFO loop, each with 100 ms of steal (one vCPU's whole
quota period), 3-7 in 30 s at a load of 2-4 (docs/servo.md, "Host pauses").

An emulated board (its machine is software in the DSP's process) uses this to tell a pause
of its host from a stall of the DSP: see ``dsp_node._loop`` and ``[hal] pause_on_steal``.
Imports nothing of the project.
"""

from __future__ import annotations

import os

_NS_PER_TICK = 1_000_000_000 // os.sysconf("SC_CLK_TCK")
STEAL_RESOLUTION_NS = _NS_PER_TICK      # /proc/stat's unit: 10 ms at USER_HZ = 100
_STEAL_FIELD = 8                        # cpuN user nice system idle iowait irq softirq steal
# The shortest gap told apart as the host's: two of /proc/stat's units, so that a whole unit
# of steal fits in it. Every gap this long measured on the VMs carried steal (module
# docstring); shorter ones are the guest's own (its scheduling, the code).
HOST_GAP_NS = 2 * STEAL_RESOLUTION_NS


def steal_ticks(stat_text: str, cpus: frozenset[int] | None) -> int | None:
    """The steal of ``cpus`` (their ``cpuN`` lines summed; None: the ``cpu`` line of all)
    in /proc/stat's ``stat_text``, USER_HZ ticks; None if a line or its steal is missing
    (a kernel without steal accounting, or a CPU the text does not list)."""
    want = None if cpus is None else {f"cpu{c}" for c in cpus}
    total, found = 0, 0
    for line in stat_text.splitlines():
        if not line.startswith("cpu"):
            break                       # the cpu lines come first
        words = line.split()
        name = words[0]
        if (want is None and name != "cpu") or (want is not None and name not in want):
            continue
        if len(words) <= _STEAL_FIELD or not words[_STEAL_FIELD].isdigit():
            return None
        total += int(words[_STEAL_FIELD])
        found += 1
    if (want is None and found != 1) or (want is not None and found != len(want)):
        return None
    return total


def describe_pauses(count: int, paused_ns: int, longest_ns: int) -> str:
    """The host pauses of a DSP loop (``dsp_node._loop``) in words, one definition for its
    own summary, ``spm run``'s and the soak's report (each puts "host pauses: " before)."""
    if not count:
        return "none (the VM's host stole no gap of the DSP's CPU)"
    return (f"{count:,} ({paused_ns / 1e6:,.0f} ms in all, the longest {longest_ns / 1e6:.0f} "
            "ms): the VM's host stole the DSP's CPU and the emulated machine paused with it")


class StealMeter:
    """The steal of the CPUs this process may run on, as ns since the last call.

    ``stolen_ns()``: steal ns accumulated since the previous call (0 at the first, and
    always 0 where the machine does not count it: ``available`` False). The CPUs are this
    process's affinity set, read at each call (a loop that pins itself after construction
    is measured on its CPU; unpinned, the steal of every CPU it may use, an upper bound of
    its own). One read of /proc/stat: ~20 us; call it on a gap, not every tick.
    """

    def __init__(self, path: str = "/proc/stat") -> None:
        self.path = path
        self._fd: int | None = None
        self._last: int | None = None
        self._cpus: frozenset[int] | None = None
        try:
            self._fd = os.open(path, os.O_RDONLY)
        except OSError:
            pass
        self._last = self._read()
        self.available = self._last is not None

    def _read(self) -> int | None:
        if self._fd is None:
            return None
        try:
            cpus = frozenset(os.sched_getaffinity(0))
            # pread at 0 each time: a buffered file object would return its stale buffer.
            text = os.pread(self._fd, 1 << 16, 0).decode("ascii", "replace")
        except OSError:
            return None
        if cpus != self._cpus:          # a new affinity: the old reading is of other CPUs
            self._cpus, self._last = cpus, None
        ticks = steal_ticks(text, cpus)
        return None if ticks is None else ticks * _NS_PER_TICK

    def stolen_ns(self) -> int:
        now = self._read()
        if now is None:
            return 0
        last, self._last = self._last, now
        return 0 if last is None else max(now - last, 0)

    def close(self) -> None:
        if self._fd is not None:
            fd, self._fd = self._fd, None
            os.close(fd)
