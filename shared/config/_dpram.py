"""Settings of the dual-port RAM (shared.dpram): the segment's name, its sizes, its timeouts."""

from __future__ import annotations

import re
from dataclasses import dataclass

from shared.config._schema import param
from shared.errors import Problem

# A file name in /dev/shm that no shell or path can misread: no '/', no leading dot or dash.
INSTANCE_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,47}")


def _power_of_two(key: str, value: int) -> list[Problem]:
    if value & (value - 1):
        return [Problem(key, str(value), "a power of two")]
    return []


@dataclass(frozen=True, eq=False)
class DpramConfig:
    """The shared-memory segment the PC and the DSP meet in (docs/dual-port-ram.md)."""

    instance: str = param("default", "", "the segment is /dev/shm/spm-<instance> (letters, "
                          "digits, '_', '.', '-'; up to 48): two emulators need two names")
    fifo_capacity: int = param(256, "entries", "setpoint FIFO slots (a power of two)",
                               ge=2, le=65536)
    telemetry_capacity: int = param(4096, "records", "telemetry ring slots (a power of two); "
                                    "older records are overwritten and counted as lost",
                                    ge=2, le=1048576)
    heartbeat_timeout_s: float = param(1.0, "s", "a side whose heartbeat is older is dead (a "
                                       "segment with no live side is stale and replaced)",
                                       gt=0, le=60)
    checksum: str = param("auto", "", "crc32 of every payload, a second guard beside the "
                          "sequence counters: auto (on unless x86-64, whose store order makes "
                          "the counters enough), on, off; the creator's choice holds",
                          choices=("auto", "on", "off"))
    read_retries: int = param(8, "reads", "attempts of a torn mailbox or ring read before the "
                              "reader reports it torn", ge=1, le=1000)

    def _check(self) -> list[Problem]:
        problems = []
        if not INSTANCE_PATTERN.fullmatch(self.instance):
            problems.append(Problem("instance", repr(self.instance),
                                    f"a name matching {INSTANCE_PATTERN.pattern}"))
        problems += _power_of_two("fifo_capacity", self.fifo_capacity)
        problems += _power_of_two("telemetry_capacity", self.telemetry_capacity)
        return problems
