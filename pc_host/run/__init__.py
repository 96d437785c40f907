"""``spm run`` and ``spm sim``: a whole run into a run folder (docs/run-folder.md).

- ``RealtimeRun``: the DSP child process (``DspProcess``) and the PC host in this process.
- ``LockstepRun``: the lock-step harness (pc_host.lockstep), one process, virtual time.
- ``run_folder``: where a run's files go; ``render_summary``: the table printed at the end.

Never imports dsp_node or hal: the DSP is started by module name, the lock-step harness is
pc_host.lockstep's.
"""

from pc_host.run._dashboard_sink import DashboardSink
from pc_host.run._dsp_process import DspProcess
from pc_host.run._folder import run_folder
from pc_host.run._lockstep import LockstepRun
from pc_host.run._realtime import RealtimeRun, RunResult
from pc_host.run._summary import render_summary
from pc_host.run._tee import Tee

__all__ = ["DashboardSink", "DspProcess", "LockstepRun", "RealtimeRun", "RunResult", "Tee",
           "render_summary", "run_folder"]
