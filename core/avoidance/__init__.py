"""Reactive obstacle avoidance from range sensors."""

from core.avoidance.impedance import ImpedanceAvoidance, ImpedanceParams

__all__ = ["ImpedanceAvoidance", "ImpedanceParams"]
