"""Code shared by both processes: configuration, geometry and kinematics, the per-tick
records, clocks, the dual-port RAM.

This package imports nothing else of the project; ``hal``, ``dsp_node`` and ``pc_host``
build on it.
"""
