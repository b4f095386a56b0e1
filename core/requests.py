"""Mission requests as value types: what a client (REST, GUI, MES) asks the navigator to do.

The console's web layer builds these and hands them to the composition root, which turns
them into the runtime's own requests; :meth:`GoalRequest.overrides` gives the mission
settings (``NavigatorConfig`` fields) a request changes.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from core.catalogue import DEFAULT_CONTROLLER, DEFAULT_PLANNER
from core.geometry import Pose
from core.nav.navigator import Avoidance
from core.trajectory import Reference, make_shape


@dataclass(frozen=True)
class GoalRequest:
    """Plan to ``goal`` (from ``start``, or the robot's pose when None) and drive there.

    Args:
        goal: the goal pose on the map (m, m, rad).
        start: plan from here instead of the robot's pose.
        planner: planner name (:mod:`core.catalogue`).
        controller: controller name (:mod:`core.catalogue`).
        avoid: obstacle avoidance for this mission.
        planner_options: options of the planner's parameter class that differ from the
            defaults.
        controller_params: controller parameters that differ from the defaults.
    """

    goal: Pose
    start: Pose | None = None
    planner: str = DEFAULT_PLANNER
    controller: str = DEFAULT_CONTROLLER
    avoid: Avoidance = "costmap"
    planner_options: Mapping[str, Any] = field(default_factory=dict)
    controller_params: Mapping[str, Any] = field(default_factory=dict)

    def overrides(self) -> dict[str, Any]:
        """The ``NavigatorConfig`` fields this mission sets."""
        return {
            "planner": self.planner,
            "controller": self.controller,
            "avoid": self.avoid,
            "planner_options": dict(self.planner_options),
            "controller_params": dict(self.controller_params),
        }


@dataclass(frozen=True)
class TrajectoryRequest:
    """Track one of the thesis' formula shapes, anchored at the robot's pose.

    Args:
        shape: ``line``, ``circle``, ``snail`` or ``rose``.
        radius_m: the shape's size R.
        duration_s: the trajectory's duration T.
        to_xy: a line's end point in the robot's frame (m).
        controller: controller name.
        avoid: obstacle avoidance for this mission (the thesis ran its shapes without).
        controller_params: controller parameters that differ from the defaults.
    """

    shape: str
    radius_m: float = 1.0
    duration_s: float = 40.0
    to_xy: tuple[float, float] = (3.0, 0.0)
    controller: str = DEFAULT_CONTROLLER
    avoid: Avoidance = "none"
    controller_params: Mapping[str, Any] = field(default_factory=dict)

    def reference(self) -> Reference:
        """The trajectory in the robot's frame (raises ``ValueError`` on a bad shape)."""
        return make_shape(self.shape, self.duration_s, radius_m=self.radius_m, to_xy=self.to_xy)

    def overrides(self) -> dict[str, Any]:
        """The ``NavigatorConfig`` fields this mission sets."""
        return {
            "controller": self.controller,
            "avoid": self.avoid,
            "controller_params": dict(self.controller_params),
        }
