"""Trajectory-tracking controllers behind one :class:`Controller` protocol, by name.

``pid`` and ``pid2dof`` are the thesis' laws (read soundly, see their modules); the others
are stronger unicycle tracking laws. :mod:`core.control.design` designs PID gains.
"""

from core.control.base import Command, Controller, ControllerSpec, ParamSpec
from core.control.registry import CONTROLLERS, THESIS_CONTROLLERS, make_controller

__all__ = [
    "CONTROLLERS",
    "THESIS_CONTROLLERS",
    "Command",
    "Controller",
    "ControllerSpec",
    "ParamSpec",
    "make_controller",
]
