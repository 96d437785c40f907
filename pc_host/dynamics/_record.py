"""STAND-IN for the dynamics-mailbox record of ``shared/records.py`` (the lead's module).

Same field names, units and dtypes as the issue declares them; when shared/records.py lands,
this module becomes ``from shared.records import DYNAMICS_MAILBOX`` (and shared/records.py
joins ``shared.numba_cache.KERNEL_SOURCES``: the record's layout is compiled into the PC
cycle's kernel). Aligned (``align=True``) so that the compiled code reads every field at its
natural alignment.
"""

from __future__ import annotations

import numpy as np

DYNAMICS_MAILBOX = np.dtype([
    ("tick", np.int64),  # DSP tick of the feedback the model is computed from
    ("pose_m_rad", np.float64, (6,)),  # X = [x, y, z, alpha, beta, gamma], m and rad
    ("pose_rate", np.float64, (6,)),  # X_dot, m/s and rad/s
    ("m_kg", np.float64, (6, 6)),  # M of eq. (6), kg
    ("v_n", np.float64, (6,)),  # V incl. c l_dot, N
    ("g_n", np.float64, (6,)),  # G, N
    ("fk_status", np.int32),  # FkStatus of the forward kinematics
    ("fk_iterations", np.int32),  # Newton steps taken
    ("fk_residual_m", np.float64),  # max |l(X) - l_measured|, m (+inf if not finite)
    ("valid", np.uint8),  # 1: M, V, G, pose usable; 0: not (all zeros but the warm start)
    ("compute_ns", np.int64),  # wall time of the step that wrote the record, ns
], align=True)
