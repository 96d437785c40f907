"""The PC process: command feeding, the asynchronous model cycle, telemetry (docs/pc-host.md).

- ``RunPlan``: approach (a quintic from the present pose joining the trajectory's state),
  settle, the trajectory's tracked window, a stop at rest; ``Phase`` of each setpoint.
- ``setpoints`` / ``Feeder``: tick-indexed setpoints by IK, kept ``lookahead`` ahead.
- ``ModelCycle``: feedback mailbox -> ``shared.dynamics.PcCycle`` -> dynamics mailbox, on
  the doorbell, optionally held back by a delay.
- ``PcHost``: the shell (``spm pc``); ``Publisher``: zenoh, loopback only.

Reaches the DSP only through the dual-port RAM (never imports dsp_node or hal).
"""

from pc_host.host._cycle import ModelCycle
from pc_host.host._feed import Feeder, plan_ticks, setpoints
from pc_host.host._host import (
    START_LEAD_TICKS,
    Infeasible,
    PcHost,
    RunReport,
    require_feasible,
)
from pc_host.host._plan import Phase, RunPlan, quintic, tracking_window
from pc_host.host._zenoh import Publisher, keys, loopback_config

__all__ = ["START_LEAD_TICKS", "Feeder", "Infeasible", "ModelCycle", "PcHost",
           "Phase", "Publisher", "RunPlan", "RunReport", "keys", "loopback_config",
           "plan_ticks", "quintic", "require_feasible", "setpoints", "tracking_window"]
