"""``GET /planners``, ``GET /controllers`` and ``POST /plan``: what can be chosen, and a dry run."""

from __future__ import annotations

import asyncio
import contextlib
import dataclasses
from collections.abc import Awaitable
from typing import Any, TypeVar

from fastapi import APIRouter, HTTPException, Request, status

from core.catalogue import CONTROLLERS, PLANNERS
from core.errors import RobotLinkError
from server.api.deps import PlanUser, Reader, RuntimeDep
from server.api.problems import problems
from server.api.schemas import (
    AlgorithmPublic,
    CapabilitiesPublic,
    ParamPublic,
    PlanPublic,
    PlanRequest,
)
from server.runtime import PlanQuery, PlanSlotsBusy

router = APIRouter(tags=["planning"])
T = TypeVar("T")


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


async def _unless_gone(request: Request, work: Awaitable[T]) -> T:
    """``work``'s result; if the HTTP caller goes away first (closed, timed out) ``work`` is
    cancelled (a plan's worker ends its search) and a 503 is raised that nobody reads."""
    task = asyncio.ensure_future(work)

    async def gone() -> None:
        while (await request.receive())["type"] != "http.disconnect":
            pass

    watcher = asyncio.ensure_future(gone())
    try:
        await asyncio.wait({task, watcher}, return_when=asyncio.FIRST_COMPLETED)
    finally:  # also when this handler itself is cancelled
        watcher.cancel()
        if not task.done():
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await task
    if task.cancelled():
        raise HTTPException(
            status.HTTP_503_SERVICE_UNAVAILABLE, "the caller went away; the plan was cancelled"
        )
    return task.result()


@router.post(
    "/plan",
    operation_id="plan_path",
    response_model=PlanPublic,
    responses=problems(
        {
            409: "no collision-free path joins the start and the goal",
            422: "the start or the goal is off the map or in an obstacle, an option is unknown "
            "or out of its bounds, or the planner's budget ran out",
            500: "the planner failed in a way carga has no name for, or its worker died "
            "(the detail says how)",
            503: "no start given and no robot pose yet, or PLAN_SLOTS plans are being made",
        }
    ),
)
async def plan_path(
    body: PlanRequest, runtime: RuntimeDep, request: Request, _: PlanUser
) -> PlanPublic:
    """Plan a path on the active map without moving the robot (needs the ``plan`` right).

    The start defaults to the robot's pose; obstacles are inflated by the robot's radius plus
    5 cm unless ``options.inflate_m`` says otherwise. The plan is made in a planning worker
    (at most PLAN_SLOTS at once), never on the control loop; a caller that goes away ends it.
    """
    obs = runtime.observation
    if body.start is not None:
        start: Any = body.start.to_pose(float("nan"))
        start = (start.x, start.y) if body.start.theta is None else (start.x, start.y, start.theta)
    elif obs is not None:
        start = (obs.pose.x, obs.pose.y, obs.pose.theta)
    else:
        raise RobotLinkError("no robot pose yet; give a start")
    goal = body.goal
    goal_t = (goal.x, goal.y) if goal.theta is None else (goal.x, goal.y, goal.theta)
    options = {"inflate_m": runtime.defaults.inflate_m, **body.options}
    query = PlanQuery(runtime.grid, start, goal_t, body.planner, options)
    try:
        result = await _unless_gone(request, runtime.plan_once(query))
    except PlanSlotsBusy as err:
        raise HTTPException(status.HTTP_503_SERVICE_UNAVAILABLE, str(err)) from err
    return PlanPublic(
        planner=result.planner,
        length_m=result.length_m,
        time_s=result.time_s,
        poses=[[float(x), float(y), float(t)] for x, y, t in result.poses],
        stats={k: v for k, v in result.stats.items() if isinstance(v, (int, float, str, bool))},
    )
