"""``python -m dsp_node``: the DSP process (``spm dsp`` execs it); see dsp_node._process.

``python -m dsp_node --warm-up [--launcher-pid PID]``: only load (compile, on a new
checkout) the DSP's own kernels into numba's cache and exit 0; the launchers run it beside
the PC's compile so that the two sides compile in parallel (pc_host.run._warm).
"""

import sys

if sys.argv[1:2] == ["--warm-up"]:
    from dsp_node._process import warm_kernels

    sys.exit(warm_kernels(sys.argv[2:]))

from dsp_node._process import main

sys.exit(main())
