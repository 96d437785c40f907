"""Code shared by both processes: configuration, kinematics, clocks, and (later) the DPRAM map.

This package imports nothing else of the project; ``hal``, ``dsp_node`` and ``pc_host``
build on it.
"""
