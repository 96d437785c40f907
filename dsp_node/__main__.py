"""``python -m dsp_node``: the DSP process (``spm dsp`` execs it); see dsp_node._process."""

import sys

from dsp_node._process import main

sys.exit(main())
