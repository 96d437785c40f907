"""The lock-step harness (``spm sim``): the PC's and the DSP's steps in one process on a
virtual clock, deterministic and faster than real time (docs/lockstep.md).

- ``run_lockstep(config, trajectory, *, step=False, duration_s=None, sink=None,
  progress=None, checked=False) -> LockstepResult`` (PcHost's RunReport);
- ``check_lockstep(config, trajectory)``: what it refuses before anything exists;
- ``lockstep_config(config)``: the configuration one run uses (its own segment, the model
  delay of ``[lockstep]``);
- ``reap_lockstep(timeout_ns)``: the segments of killed harnesses removed (each run does it).

The one module that imports both sides (dsp_node and hal; ARCHITECTURE.md).
"""

from pc_host.lockstep._harness import (
    IDLE_TICKS,
    PROGRESS_TICKS,
    LockstepResult,
    check_lockstep,
    lockstep_config,
    reap_lockstep,
    run_lockstep,
)

__all__ = ["IDLE_TICKS", "PROGRESS_TICKS", "LockstepResult", "check_lockstep",
           "lockstep_config", "reap_lockstep", "run_lockstep"]
