"""The simulated robot: drive plant (and, with the world model, sonar and collisions)."""

from core.sim.plant import DiffDrivePlant, PlantOptions, quantize_vel2, quantize_vel_rvel

__all__ = ["DiffDrivePlant", "PlantOptions", "quantize_vel2", "quantize_vel_rvel"]
