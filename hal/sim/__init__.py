"""The simulated board (backend ``sim``): register-level port, devices, MuJoCo plant.

``SimPort`` is importable on any machine; MuJoCo loads when the port opens.
``hal.sim.mujoco_model`` is the one MuJoCo model builder of the machine.
"""

from hal.sim._port import SimPort

__all__ = ["SimPort"]
