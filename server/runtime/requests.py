"""What the outside world may ask of the runtime: one frozen value per request.

REST routes, the WebSocket, the scene and the VDA 5050 bridge all hand one of these to
:meth:`server.runtime.Runtime.submit`; the loop task applies them one at a time, so the
navigator has one owner.
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from core.errors import CargaError
from core.geometry import Pose
from core.localization.base import Localizer, PoseSpread
from core.maps.grid import OccupancyGrid
from core.nav.navigator import Navigator
from core.planning import PlanResult
from core.trajectory import Reference


@dataclass(frozen=True)
class GoTo:
    """Plan to ``goal`` (from ``start`` or the robot's pose) and drive there."""

    goal: Pose
    start: Pose | None = None
    overrides: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Follow:
    """Track a formula trajectory anchored at the robot's pose."""

    reference: Reference
    overrides: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Cancel:
    """End the mission; the robot stops."""


@dataclass(frozen=True)
class Stop:
    """Stop the robot (and the mission) now."""


@dataclass(frozen=True)
class EStop:
    """Emergency stop: motors off until a :class:`Reset`."""


@dataclass(frozen=True)
class Reset:
    """Clear an emergency stop."""


@dataclass(frozen=True)
class Teleop:
    """Drive directly for at most ``hold_s`` (a dead-man: repeat to keep moving)."""

    v_mps: float
    omega_radps: float
    hold_s: float = 0.5


@dataclass(frozen=True)
class SetMap:
    """Navigate on another map from now on."""

    grid: OccupancyGrid


@dataclass(frozen=True)
class SetPose:
    """The robot stands at ``pose`` on the map (an operator's "set pose"; ``spread`` is how
    sure the operator is)."""

    pose: Pose
    spread: PoseSpread | None = None


Request = GoTo | Follow | Cancel | Stop | EStop | Reset | Teleop | SetMap | SetPose

#: Requests that move the robot: refused at once while the robot link is down.
MOVES_ROBOT: tuple[type, ...] = (GoTo, Follow, Teleop)

#: Makes the localizer for a map, given the robot's map pose at its next report.
LocalizerFactory = Callable[[OccupancyGrid, Pose], Localizer]


@dataclass(frozen=True)
class PlanDone:
    """A plan made off the loop (or why it failed) for ``mission``, planned from ``start``.

    ``crashed``: planning raised what no planner raises on purpose (a bug, memory, a dead
    worker); the mission fails instead of retrying.
    """

    result: PlanResult | CargaError
    start: Pose
    mission: int
    crashed: bool = False


@dataclass(frozen=True)
class MapReady:
    """A navigator for a :class:`SetMap`, built off the loop, ready to take over."""

    navigator: Navigator
    mission: int


@dataclass
class Pending:
    """A request in the loop's queue and the future its caller awaits (``None``: internal)."""

    request: Request | PlanDone | MapReady
    reply: asyncio.Future[Any] | None = None

    @property
    def abandoned(self) -> bool:
        """The caller has gone (timed out or was cancelled): the request is dropped."""
        return self.reply is not None and self.reply.done()
