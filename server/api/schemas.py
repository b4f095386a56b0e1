"""Pydantic schemas of the REST API (one family per resource; SI units, radians)."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field
from pydantic.types import FiniteFloat

from core.catalogue import DEFAULT_CONTROLLER, DEFAULT_PLANNER, ControllerName, PlannerName
from core.geometry import Pose
from core.nav.navigator import NavState
from core.params import ParamSpec

#: ``[x_m, y_m, theta_rad]``. A fixed-length list rather than a tuple: a tuple becomes
#: ``prefixItems``, which some OpenAPI tools still rewrite to draft-4 ``items: [...]`` and then
#: reject under OpenAPI 3.1 (schemathesis 4.32 did, on every answer of POST /plan).
PoseTriple = Annotated[list[float], Field(min_length=3, max_length=3)]
#: ``[x_m, y_m]`` of the map's lower-left corner (same reason).
XYPair = Annotated[list[float], Field(min_length=2, max_length=2)]
#: ``[rows, columns]`` of the grid (same reason).
CellPair = Annotated[list[int], Field(min_length=2, max_length=2)]

NavStatus = Literal["idle", "planning", "moving", "arrived", "failed", "cancelled"]


class PoseIn(BaseModel):
    """A pose in the map frame: metres and radians (theta optional: free heading)."""

    model_config = ConfigDict(extra="forbid")

    x: FiniteFloat = Field(description="x in metres")
    y: FiniteFloat = Field(description="y in metres")
    theta: FiniteFloat | None = Field(default=None, description="heading in radians (CCW from +x)")

    def to_pose(self, default_theta: float = 0.0) -> Pose:
        """The core value type."""
        return Pose(self.x, self.y, default_theta if self.theta is None else self.theta)


class PoseOut(BaseModel):
    """A pose in the map frame: metres and radians."""

    x: float
    y: float
    theta: float

    @staticmethod
    def of(p: Pose) -> PoseOut:
        return PoseOut(x=p.x, y=p.y, theta=p.theta)


Avoid = Literal["costmap", "impedance", "none"]
__all__ = ["ControllerName", "PlannerName"]  # the catalogue's literals, re-exported


class GoalRequest(BaseModel):
    """``POST /navigation/goal``: plan to a goal and drive there."""

    model_config = ConfigDict(extra="forbid")

    goal: PoseIn
    start: PoseIn | None = Field(default=None, description="plan from here instead of the robot")
    planner: PlannerName = DEFAULT_PLANNER
    controller: ControllerName = DEFAULT_CONTROLLER
    avoid: Avoid = Field(default="costmap", description="obstacle avoidance for this mission")
    options: dict[str, Any] = Field(
        default_factory=dict,
        description="planner options (see GET /planners, e.g. connect, seed, inflate_m) and "
        "controller parameters under the key 'controller' (see GET /controllers)",
    )


class TrajectoryRequest(BaseModel):
    """``POST /navigation/trajectory``: one of the thesis' formula shapes from the robot's pose."""

    model_config = ConfigDict(extra="forbid")

    shape: Literal["line", "circle", "snail", "rose"]
    radius_m: FiniteFloat = Field(default=1.0, ge=0.05, le=20, description="size R in metres")
    duration_s: FiniteFloat = Field(default=40.0, ge=1, le=3600, description="T in seconds")
    to: PoseIn | None = Field(default=None, description="line end point, in the robot's frame")
    controller: ControllerName = DEFAULT_CONTROLLER
    avoid: Avoid = "none"
    params: dict[str, Any] = Field(
        default_factory=dict, description="controller parameters (see GET /controllers)"
    )


class PlanRequest(BaseModel):
    """``POST /plan``: plan a path without moving."""

    model_config = ConfigDict(extra="forbid")

    start: PoseIn | None = Field(default=None, description="default: the robot's pose")
    goal: PoseIn
    planner: PlannerName = "astar"
    options: dict[str, Any] = Field(
        default_factory=dict, description="planner options (see GET /planners)"
    )


class PlanPublic(BaseModel):
    """A planned path."""

    planner: str
    length_m: float
    time_s: float
    poses: list[PoseTriple] = Field(description="[x_m, y_m, theta_rad] along the path")
    stats: dict[str, Any]


class NavigationPublic(BaseModel):
    """The navigator's state."""

    status: NavStatus
    reason: str = ""
    mode: Literal["none", "goal", "trajectory"]
    t_s: float
    pose: PoseOut | None
    goal: PoseOut | None
    reference: PoseOut | None
    error_m: float
    zone: str
    replans: int
    planner: str
    controller: str
    path_length_m: float | None

    @staticmethod
    def of(s: NavState) -> NavigationPublic:
        import numpy as np

        ref = s.reference
        length = None
        if s.path is not None and len(s.path) > 1:
            length = float(np.hypot(np.diff(s.path[:, 0]), np.diff(s.path[:, 1])).sum())
        return NavigationPublic(
            status=s.status,
            reason=s.reason,
            mode=s.mode,
            t_s=s.t_s,
            pose=PoseOut.of(s.pose) if s.pose else None,
            goal=PoseOut.of(s.goal) if s.goal else None,
            reference=PoseOut(x=ref.x_m, y=ref.y_m, theta=ref.theta_rad) if ref else None,
            error_m=s.error_m,
            zone=s.zone,
            replans=s.replans,
            planner=s.planner,
            controller=s.controller,
            path_length_m=length,
        )


class TeleopRequest(BaseModel):
    """``POST /robot/teleop``: drive directly; repeat within ``hold_s`` to keep moving."""

    model_config = ConfigDict(extra="forbid")

    v_mps: FiniteFloat = Field(ge=-1.2, le=1.2)
    omega_radps: FiniteFloat = Field(ge=-5.3, le=5.3)
    hold_s: FiniteFloat = Field(default=0.5, gt=0, le=2.0, description="dead-man timeout")


class RobotPublic(BaseModel):
    """What the robot reports."""

    connected: bool
    estopped: bool
    t_s: float | None
    pose: PoseOut | None
    v_mps: float | None
    omega_radps: float | None
    left_mps: float | None
    right_mps: float | None
    battery_v: float | None
    stalled: bool | None
    sonar_m: list[float | None]


class ParamPublic(BaseModel):
    """One parameter: its type, default, unit, bounds and help."""

    name: str
    type: Literal["number", "integer", "boolean", "string"]
    default: float | int | bool | str | None = Field(
        description="null: the algorithm chooses (e.g. scaled with the map)"
    )
    unit: str = Field(default="", description="empty for plain numbers and flags")
    minimum: float | None = None
    maximum: float | None = None
    exclusive_minimum: bool = Field(default=False, description="the minimum is not allowed")
    exclusive_maximum: bool = Field(default=False, description="the maximum is not allowed")
    nullable: bool = Field(default=False, description="null is allowed")
    help: str
    choices: list[str] = Field(default_factory=list)

    @staticmethod
    def of(p: ParamSpec) -> ParamPublic:
        return ParamPublic(
            name=p.name,
            type=p.kind,
            default=p.default,
            unit=p.unit,
            minimum=p.minimum,
            maximum=p.maximum,
            exclusive_minimum=p.exclusive_minimum,
            exclusive_maximum=p.exclusive_maximum,
            nullable=p.nullable,
            help=p.help,
            choices=list(p.choices),
        )


class CapabilitiesPublic(BaseModel):
    """What a planner can do."""

    returns_curves: bool = Field(description="every path is a drivable curve")
    supports_dubins: bool = Field(description="steering 'dubins' gives Dubins curves")
    supports_reverse: bool = Field(description="reverse lets paths drive backwards")
    may_fall_back_to: str | None = Field(
        description="the planner a mission tries when this one finds no path in its budget"
    )


class AlgorithmPublic(BaseModel):
    """A planner or a controller and its parameters."""

    name: str
    description: str
    params: list[ParamPublic]
    capabilities: CapabilitiesPublic | None = Field(default=None, description="planners only")


class MapPublic(BaseModel):
    """A map the console knows."""

    id: str
    name: str
    width_m: float
    height_m: float
    resolution_m: float
    origin: XYPair = Field(description="[x_m, y_m] of the grid's lower-left corner")
    cells: CellPair = Field(description="[rows, columns] of the grid")
    stations: dict[str, PoseOut]
    source: Literal["builtin", "uploaded"]
    active: bool


class ActiveMapRequest(BaseModel):
    """``PUT /maps/active``."""

    model_config = ConfigDict(extra="forbid")

    id: str


class RunPublic(BaseModel):
    """A mission's run log."""

    id: str
    kind: str
    started_at: float
    ended_at: float | None
    status: str
    reason: str
    planner: str
    controller: str
    goal: dict[str, float] | None
    ticks: int
    max_error_m: float
