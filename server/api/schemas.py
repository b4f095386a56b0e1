"""Pydantic schemas of the REST API (one family per resource; SI units, radians)."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field
from pydantic.types import FiniteFloat

from core.geometry import Pose
from core.navigator import NavState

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
PlannerName = Literal["astar", "rrt", "rrtstar", "hybrid_astar"]


class GoalRequest(BaseModel):
    """``POST /navigation/goal``: plan to a goal and drive there."""

    model_config = ConfigDict(extra="forbid")

    goal: PoseIn
    start: PoseIn | None = Field(default=None, description="plan from here instead of the robot")
    planner: PlannerName = "hybrid_astar"
    controller: str = "kanayama-pred"
    avoid: Avoid = Field(default="costmap", description="obstacle avoidance for this mission")
    options: dict[str, Any] = Field(
        default_factory=dict,
        description="planner options (PlanOptions fields, e.g. connect, seed, inflate_m) and "
        "controller parameters under the key 'controller'",
    )


class TrajectoryRequest(BaseModel):
    """``POST /navigation/trajectory``: one of the thesis' formula shapes from the robot's pose."""

    model_config = ConfigDict(extra="forbid")

    shape: Literal["line", "circle", "snail", "rose"]
    radius_m: FiniteFloat = Field(default=1.0, ge=0.05, le=20, description="size R in metres")
    duration_s: FiniteFloat = Field(default=40.0, ge=1, le=3600, description="T in seconds")
    to: PoseIn | None = Field(default=None, description="line end point, in the robot's frame")
    controller: str = "kanayama-pred"
    avoid: Avoid = "none"
    params: dict[str, Any] = Field(default_factory=dict, description="controller parameters")


class PlanRequest(BaseModel):
    """``POST /plan``: plan a path without moving."""

    model_config = ConfigDict(extra="forbid")

    start: PoseIn | None = Field(default=None, description="default: the robot's pose")
    goal: PoseIn
    planner: PlannerName = "astar"
    options: dict[str, Any] = Field(default_factory=dict, description="PlanOptions fields")


class PlanPublic(BaseModel):
    """A planned path."""

    planner: str
    length_m: float
    time_s: float
    poses: list[tuple[float, float, float]]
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
    """One parameter with its default."""

    name: str
    default: Any
    help: str
    choices: list[str] = Field(default_factory=list)


class AlgorithmPublic(BaseModel):
    """A planner or a controller and its parameters."""

    name: str
    description: str
    params: list[ParamPublic]


class MapPublic(BaseModel):
    """A map the console knows."""

    id: str
    name: str
    width_m: float
    height_m: float
    resolution_m: float
    origin: tuple[float, float]
    cells: tuple[int, int]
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
