"""Moved to :mod:`core.scenarios.tracking`; this re-export goes at integration."""

from core.scenarios.tracking import run_tracking

__all__ = ["run_tracking"]
