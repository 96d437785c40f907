"""``spm soak``: both processes for minutes or hours, the trajectory repeated, timing
reported against the machine's floor, in a memory that does not grow (docs/soak.md).

- ``Soak(config, trajectory, folder, SoakSettings(...)).run()``: the soak into its folder;
- ``SoakAggregate``: the run-log sink that keeps its figures in a fixed footprint;
- ``compare(a, b)``: two soak folders side by side, the ratio of every figure.
"""

from pc_host.soak._aggregate import SoakAggregate
from pc_host.soak._compare import compare, flatten
from pc_host.soak._runner import LOG_MODES, Soak, SoakSettings, default_cyclictest
from pc_host.soak._write import SOAK_FILE

__all__ = ["LOG_MODES", "SOAK_FILE", "Soak", "SoakAggregate", "SoakSettings", "compare",
           "default_cyclictest", "flatten"]
