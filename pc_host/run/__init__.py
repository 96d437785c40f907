"""``spm run`` and ``spm sim``: a whole run into a run folder (docs/run-folder.md).

- ``RealtimeRun``: the DSP child process (``DspProcess``) and the PC host in this process.
- ``LockstepRun``: the lock-step harness (pc_host.lockstep), one process, virtual time.
- ``run_folder``: where a run's files go; ``render_summary``: the table printed at the end.

Never imports dsp_node or hal: the DSP is started by module name, the lock-step harness is
pc_host.lockstep's. ``pc_host.run._warm`` (the DSP's compile beside the PC's) is imported by
the CLI's entry before any kernel: so the names below load on first use (PEP 562), not with
the package.
"""

import importlib

_EXPORTS = {
    "DashboardSink": "pc_host.run._dashboard_sink", "DspProcess": "pc_host.run._dsp_process",
    "run_folder": "pc_host.run._folder", "LockstepRun": "pc_host.run._lockstep",
    "RealtimeRun": "pc_host.run._realtime", "RunResult": "pc_host.run._realtime",
    "render_summary": "pc_host.run._summary", "Tee": "pc_host.run._tee",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name not in _EXPORTS:
        raise AttributeError(f"module 'pc_host.run' has no attribute {name!r}")
    value = getattr(importlib.import_module(_EXPORTS[name]), name)
    globals()[name] = value
    return value
