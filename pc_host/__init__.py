"""The PC-side process: dynamics model, trajectory and command generation, host loop, CLI."""
