"""The DSP process: the 1 ms servo tick (estimator, sliding-mode law, supervisor) and its loop.

Imports ``shared`` and ``hal`` only; the PC reaches it through the DPRAM.
"""
