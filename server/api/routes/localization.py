"""Where the robot believes it is on the map, and an operator's "set pose" (RViz's 2D pose
estimate): ``GET /localization`` and ``POST /robot/pose``."""

from __future__ import annotations

import math
from typing import Annotated, Literal

from fastapi import APIRouter, Query, Request
from pydantic import BaseModel, Field

from core.geometry import Pose
from core.localization.base import PoseEstimate, PoseSpread
from server.api.deps import Driver, Reader, RuntimeDep
from server.api.problems import ROBOT_UNAVAILABLE, problems
from server.runtime import Runtime

router = APIRouter(tags=["localization"])

#: The most particles one response carries (the cloud is decimated to this).
MAX_PARTICLES = 500
#: Poses farther than this from the map's origin are refused (a typo, not a factory floor).
MAX_COORD_M = 1.0e5


class LocalizationPublic(BaseModel):
    """The localizer's belief: pose on the map, covariance, status and score."""

    localizer: str = Field(description="the pose source: 'mcl' (sonar Monte Carlo) or 'odometry'")
    t_s: float = Field(description="robot time of the report it was made from (s)")
    x: float = Field(description="estimated x on the map (m)")
    y: float = Field(description="estimated y on the map (m)")
    theta: float = Field(description="estimated heading (rad)")
    covariance: list[list[float]] = Field(
        description="3 × 3 covariance of (x m, y m, θ rad), row by row"
    )
    std_xy_m: float = Field(description="the larger standard deviation of the position (m)")
    std_theta_deg: float = Field(description="standard deviation of the heading (degrees)")
    status: Literal["localized", "uncertain", "lost"]
    score: float | None = Field(
        description="0-1: how well the sonars agree with the map (null where not measured)"
    )
    particles: list[list[float]] = Field(
        default_factory=list, description="decimated particle cloud, [x_m, y_m, theta_rad] each"
    )


class SetPoseRequest(BaseModel):
    """Where the robot stands now, as an operator sees it, and how sure they are."""

    x: float = Field(ge=-MAX_COORD_M, le=MAX_COORD_M, description="x on the map (m)")
    y: float = Field(ge=-MAX_COORD_M, le=MAX_COORD_M, description="y on the map (m)")
    theta: float = Field(ge=-4 * math.pi, le=4 * math.pi, description="heading (rad)")
    spread_xy_m: float = Field(
        default=0.25, ge=0.0, le=10.0, description="standard deviation of the position (m)"
    )
    spread_theta_rad: float = Field(
        default=math.radians(15.0),
        ge=0.0,
        le=math.pi,
        description="standard deviation of the heading (rad)",
    )


def localization_public(runtime: Runtime, name: str, particles: int) -> LocalizationPublic:
    """The runtime's latest estimate as the API shows it."""
    est: PoseEstimate = runtime.localization()
    cloud = runtime.particles(particles) if particles > 0 else None
    return LocalizationPublic(
        localizer=name,
        t_s=est.t_s,
        x=est.pose.x,
        y=est.pose.y,
        theta=est.pose.theta,
        covariance=[list(row) for row in est.covariance],
        std_xy_m=est.std_xy_m,
        std_theta_deg=math.degrees(est.std_theta_rad),
        status=est.status,
        score=est.score if math.isfinite(est.score) else None,
        particles=[] if cloud is None else [[float(v) for v in row] for row in cloud],
    )


@router.get("/localization", operation_id="get_localization", response_model=LocalizationPublic)
async def get_localization(
    request: Request,
    runtime: RuntimeDep,
    _: Reader,
    particles: Annotated[int, Query(ge=0, le=MAX_PARTICLES, description="cloud size")] = 0,
) -> LocalizationPublic:
    """The robot's pose on the map as the localizer believes it."""
    return localization_public(runtime, _localizer_name(request), particles)


@router.post(
    "/robot/pose",
    operation_id="set_robot_pose",
    response_model=LocalizationPublic,
    responses=problems({503: ROBOT_UNAVAILABLE}),
)
async def set_robot_pose(
    request: Request, body: SetPoseRequest, runtime: RuntimeDep, _: Driver
) -> LocalizationPublic:
    """Tell the localizer where the robot is (a lost robot drives on once it is localized)."""
    spread = PoseSpread(body.spread_xy_m, body.spread_theta_rad)
    await runtime.set_pose(Pose(body.x, body.y, body.theta), spread)
    return localization_public(runtime, _localizer_name(request), 0)


def _localizer_name(request: Request) -> str:
    """The localizer the app was built with (``custom`` for one handed in by a test)."""
    return str(getattr(request.app.state, "localizer_name", "custom"))
