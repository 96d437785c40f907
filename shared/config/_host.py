"""Settings of the PC process (``[host]``) and of its zenoh telemetry (``[telemetry]``)."""

from __future__ import annotations

from dataclasses import dataclass

from shared.config._schema import param
from shared.errors import Problem


@dataclass(frozen=True, eq=False)
class HostConfig:
    """The PC's feeding of setpoints, its model cycle and its approach move (docs/pc-host.md)."""

    lookahead_s: float = param(0.2, "s", "setpoints kept in the FIFO ahead of the DSP's tick "
                               "(fewer if the FIFO is smaller): a PC stall shorter than this "
                               "does not run the FIFO dry", gt=0, le=10)
    settle_s: float = param(0.3, "s", "hold at rest after the approach move, before tracking "
                            "(and after the trajectory, before the stop)", ge=0, le=60)
    approach_margin: float = param(0.5, "", "the approach move uses at most this share of the "
                                   "actuator's speed and acceleration limits", gt=0, le=1)
    model_delay_s: float = param(0.0, "s", "hold each dynamics result back this long before it "
                                 "is written (the paper's PC took 2-3 ms)", ge=0, le=0.1)
    command_timeout_s: float = param(2.0, "s", "longest wait for the DSP to acknowledge a "
                                     "command or reach a state", gt=0, le=600)
    wake_timeout_s: float = param(0.01, "s", "longest sleep on the doorbell before the loop "
                                  "looks at the DSP's state anyway", gt=0, le=1)
    rt_priority: int = param(10, "", "SCHED_FIFO priority of the PC's feeding thread in real "
                             "time, below the DSP's (spm dsp --rt-priority, default 20); 0: "
                             "not asked; refused (no privilege): one warning", ge=0, le=98)
    max_resumes: int = param(3, "holds", "HOLDs of the DSP in one run that the PC resumes "
                             "from (re-planned from where the platform stands); the next one "
                             "ends the run; 0: any HOLD ends it", ge=0, le=1000)


LOOPBACK = "127.0.0.1"


@dataclass(frozen=True, eq=False)
class TelemetryConfig:
    """Zenoh publishing of the DSP's telemetry and the PC's status; loopback only."""

    enabled: bool = param(True, "", "publish over zenoh")
    port: int = param(7447, "", f"the tcp port on {LOOPBACK} (never another address)",
                      ge=1, le=65535)
    role: str = param("listen", "", "listen on the port (subscribers connect) or connect to a "
                      "router or peer listening there", choices=("listen", "connect"))
    batch_s: float = param(0.05, "s", "telemetry drained and published once per this period",
                           gt=0, le=10)
    status_s: float = param(0.2, "s", "the PC's status published once per this period",
                            gt=0, le=60)

    def _check(self) -> list[Problem]:
        if self.status_s < self.batch_s:
            return [Problem("status_s", f"{self.status_s:g}",
                            f"at least batch_s = {self.batch_s:g} s")]
        return []
