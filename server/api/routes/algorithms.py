"""``GET /planners``, ``GET /controllers`` and ``POST /plan``: what can be chosen, and a dry run."""

from __future__ import annotations

import asyncio
import dataclasses
import logging
import threading
from typing import Any

from fastapi import APIRouter, HTTPException, status

from core.catalogue import CONTROLLERS, PLANNERS
from core.errors import CargaError, PlanningError, RobotLinkError
from core.maps import OccupancyGrid
from core.planning import PlanResult, plan
from server.api.deps import Reader, RuntimeDep
from server.api.problems import problems
from server.api.schemas import (
    AlgorithmPublic,
    CapabilitiesPublic,
    ParamPublic,
    PlanPublic,
    PlanRequest,
)

router = APIRouter(tags=["planning"])
log = logging.getLogger("carga.api")

#: Dry-run plans made at once (one per core of the machine the console is sized for); more
#: are refused with 503 instead of queueing threads that each hold a planner's memory.
PLAN_SLOTS = 2
_plan_slots = threading.BoundedSemaphore(PLAN_SLOTS)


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


def plan_guarded(
    grid: OccupancyGrid, start: Any, goal: Any, planner: str, options: dict[str, Any]
) -> PlanResult:
    """:func:`core.planning.plan` whose every failure is a ``CargaError`` naming what failed.

    A planner's own errors (``NoPath``, ``StartOccupied``…) pass through; anything else
    (a ``ValueError`` or ``MemoryError`` from inside a planner, a bug) becomes a
    ``PlanningError`` saying so, so the request gets a problem answer instead of a traceback.
    """
    try:
        return plan(grid, start, goal, planner, **options)
    except CargaError:
        raise
    except MemoryError as err:
        raise PlanningError(
            f"planner {planner!r} ran out of memory; lower options.iterations or "
            "options.time_limit_s (GET /planners lists their limits)"
        ) from err
    except Exception as err:
        log.exception("planner %r failed", planner)
        raise PlanningError(
            f"planner {planner!r} failed with {type(err).__name__}: {err}; no path was made "
            "(a fault of carga, not of the request: report it with the request body)"
        ) from err


def _plan_in_slot(
    grid: OccupancyGrid, start: Any, goal: Any, planner: str, options: dict[str, Any]
) -> PlanResult:
    """:func:`plan_guarded` in a slot the caller took; freed when the planner returns, even
    if the request that asked for it has gone."""
    try:
        return plan_guarded(grid, start, goal, planner, options)
    finally:
        _plan_slots.release()


@router.post(
    "/plan",
    operation_id="plan_path",
    response_model=PlanPublic,
    responses=problems(
        {
            409: "no collision-free path joins the start and the goal",
            422: "the start or the goal is off the map or in an obstacle, an option is unknown "
            "or out of its bounds, or the planner's budget ran out",
            500: "the planner failed in a way carga has no name for (the detail says how)",
            503: "no start given and no robot pose yet, or PLAN_SLOTS plans are being made",
        }
    ),
)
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
        raise RobotLinkError("no robot pose yet; give a start")
    goal = body.goal
    goal_t = (goal.x, goal.y) if goal.theta is None else (goal.x, goal.y, goal.theta)
    options = {"inflate_m": runtime.defaults.inflate_m, **body.options}
    if not _plan_slots.acquire(blocking=False):
        raise HTTPException(
            status.HTTP_503_SERVICE_UNAVAILABLE,
            f"{PLAN_SLOTS} plans are being made already; retry when one has finished",
        )
    # the catalogue bounds iterations and time_limit_s, so the thread ends in bounded time
    result = await asyncio.to_thread(
        _plan_in_slot, runtime.grid, start, goal_t, body.planner, options
    )
    return PlanPublic(
        planner=result.planner,
        length_m=result.length_m,
        time_s=result.time_s,
        poses=[[float(x), float(y), float(t)] for x, y, t in result.poses],
        stats={k: v for k, v in result.stats.items() if isinstance(v, (int, float, str, bool))},
    )
