"""Moved to :mod:`core.scenarios.mission`; this re-export goes at integration."""

from core.scenarios.mission import run_mission

__all__ = ["run_mission"]
