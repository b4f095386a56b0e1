"""``GET /planners``, ``GET /controllers`` and ``POST /plan``: what can be chosen, and a dry run."""

from __future__ import annotations

import asyncio
import dataclasses
from typing import Any

from fastapi import APIRouter

from core.catalogue import CONTROLLERS, PLANNERS
from core.planning import plan
from server.api.deps import Reader, RuntimeDep
from server.api.schemas import (
    AlgorithmPublic,
    CapabilitiesPublic,
    ParamPublic,
    PlanPublic,
    PlanRequest,
)

router = APIRouter(tags=["planning"])


@router.get("/planners", operation_id="list_planners", response_model=list[AlgorithmPublic])
async def list_planners(_: Reader) -> list[AlgorithmPublic]:
    """The planners, with the options each reads (type, default, unit, bounds, help) and
    what each can do."""
    return [
        AlgorithmPublic(
            name=spec.name,
            description=spec.summary,
            params=[ParamPublic.of(p) for p in spec.param_specs],
            capabilities=CapabilitiesPublic(**dataclasses.asdict(spec.capabilities)),
        )
        for spec in PLANNERS.values()
    ]


@router.get("/controllers", operation_id="list_controllers", response_model=list[AlgorithmPublic])
async def list_controllers(_: Reader) -> list[AlgorithmPublic]:
    """The tracking controllers, with their parameters (type, default, unit, bounds, help)."""
    return [
        AlgorithmPublic(
            name=spec.name,
            description=spec.summary,
            params=[ParamPublic.of(p) for p in spec.param_specs],
        )
        for spec in CONTROLLERS.values()
    ]


@router.post("/plan", operation_id="plan_path", response_model=PlanPublic)
async def plan_path(body: PlanRequest, runtime: RuntimeDep, _: Reader) -> PlanPublic:
    """Plan a path on the active map without moving the robot.

    The start defaults to the robot's pose; obstacles are inflated by the robot's radius plus
    5 cm unless ``options.inflate_m`` says otherwise.
    """
    obs = runtime.observation
    if body.start is not None:
        start: Any = body.start.to_pose(float("nan"))
        start = (start.x, start.y) if body.start.theta is None else (start.x, start.y, start.theta)
    elif obs is not None:
        start = (obs.pose.x, obs.pose.y, obs.pose.theta)
    else:
        from core.errors import RobotLinkError

        raise RobotLinkError("no robot pose yet; give a start")
    goal = body.goal
    goal_t = (goal.x, goal.y) if goal.theta is None else (goal.x, goal.y, goal.theta)
    options = {"inflate_m": runtime.defaults.inflate_m, **body.options}
    result = await asyncio.to_thread(plan, runtime.grid, start, goal_t, body.planner, **options)
    return PlanPublic(
        planner=result.planner,
        length_m=result.length_m,
        time_s=result.time_s,
        poses=[(float(x), float(y), float(t)) for x, y, t in result.poses],
        stats={k: v for k, v in result.stats.items() if isinstance(v, (int, float, str, bool))},
    )
