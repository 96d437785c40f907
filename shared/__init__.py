"""Code shared by both processes: configuration, kinematics, the per-tick records, the DPRAM.

This package imports nothing else of the project; ``hal``, ``dsp_node`` and ``pc_host``
build on it.
"""
