"""Moved to :mod:`core.scenarios.missions`; this re-export goes at integration."""

from core.scenarios.missions import KINDS, SOLVABLE_INFLATE_M, random_mission

__all__ = ["KINDS", "SOLVABLE_INFLATE_M", "random_mission"]
