"""Navigation: go to a goal, run a formula trajectory, cancel, and read the state."""

from __future__ import annotations

import math
from typing import Any

from fastapi import APIRouter, Request

from core.control.registry import make_controller
from core.errors import InvalidOption
from core.planning import planner_spec
from core.planning.base import check_on_map
from core.planning.params import MAX_TIME_LIMIT_S
from core.trajectory import make_shape
from server.api.deps import Driver, Reader, RuntimeDep
from server.api.problems import ROBOT_UNAVAILABLE, problems
from server.api.schemas import GoalRequest, NavigationPublic, TrajectoryRequest
from server.runtime import Cancel, Follow, GoTo, Runtime
from server.vda5050.work_source import refuse_unless_jobs

router = APIRouter(prefix="/navigation", tags=["navigation"])

#: How long a goal's caller waits for its plan: the planner's longest budget and that of the
#: planner a mission falls back to, plus a margin (the runtime's default wait is shorter).
GOAL_ANSWER_S = 2 * MAX_TIME_LIMIT_S + 5.0


def _check_controller(runtime: Runtime, name: str, params: dict[str, Any]) -> None:
    """Refuse an unknown controller or parameter before the mission starts."""
    make_controller(name, runtime.model, runtime.nav.cycle_s, params)


def _overrides(body: GoalRequest) -> dict[str, Any]:
    options = dict(body.options)
    controller_params = options.pop("controller", {})
    if not isinstance(controller_params, dict):
        raise InvalidOption("options.controller must be an object of controller parameters")
    planner_spec(body.planner).options(options)  # unknown or out-of-bound: refused right away
    inflate = options.pop("inflate_m", None)
    out: dict[str, Any] = {
        "planner": body.planner,
        "controller": body.controller,
        "avoid": body.avoid,
        "planner_options": options,
        "controller_params": controller_params,
    }
    if inflate is not None:
        out["inflate_m"] = float(inflate)
    return out


@router.post(
    "/goal",
    operation_id="navigate_to_goal",
    response_model=NavigationPublic,
    responses=problems(
        {
            409: "no collision-free path joins the start and the goal, or a VDA 5050 master "
            "owns the robot (CARGA_WORK_SOURCE=vda5050)",
            422: "the goal (or start) is off the map or in an obstacle, or a planner option or "
            "controller parameter is unknown or out of its bounds",
            500: "planning failed in a way carga has no name for (the detail says how)",
            503: ROBOT_UNAVAILABLE,
        }
    ),
)
async def navigate_to_goal(
    body: GoalRequest, request: Request, runtime: RuntimeDep, _: Driver
) -> NavigationPublic:
    """Plan to the goal (in a worker thread) and start driving; answers once the plan is made.

    A goal in an obstacle, off the map or unreachable is answered with 422 or 409 and a
    message saying what to change; the robot does not move. While a VDA 5050 master owns the
    robot (``CARGA_WORK_SOURCE=vda5050``) every goal is refused with 409.
    """
    refuse_unless_jobs(request, "a navigation goal")
    check_on_map(runtime.grid, body.goal.to_pose(), "goal")
    overrides = _overrides(body)
    _check_controller(runtime, body.controller, overrides["controller_params"])
    start = body.start.to_pose() if body.start else None
    state = await runtime.submit(GoTo(body.goal.to_pose(), start, overrides), GOAL_ANSWER_S)
    return NavigationPublic.of(state)


@router.post(
    "/trajectory",
    operation_id="run_trajectory",
    response_model=NavigationPublic,
    responses=problems(
        {
            409: "a VDA 5050 master owns the robot (CARGA_WORK_SOURCE=vda5050)",
            422: "a controller parameter is unknown or out of its bounds, or a line has no length",
            503: ROBOT_UNAVAILABLE,
        }
    ),
)
async def run_trajectory(
    body: TrajectoryRequest, request: Request, runtime: RuntimeDep, _: Driver
) -> NavigationPublic:
    """Run a thesis shape (line, circle, snail, rose) starting from the robot's pose (409
    while a VDA 5050 master owns the robot)."""
    refuse_unless_jobs(request, "a trajectory")
    _check_controller(runtime, body.controller, body.params)
    to = (body.to.x, body.to.y) if body.to else (3.0, 0.0)
    if body.shape == "line" and math.hypot(*to) == 0:
        raise InvalidOption("a line needs an end point 'to' other than the robot's own position")
    reference = make_shape(body.shape, body.duration_s, radius_m=body.radius_m, to_xy=to)
    overrides = {"controller": body.controller, "controller_params": body.params,
                 "avoid": body.avoid}  # fmt: skip
    state = await runtime.submit(Follow(reference, overrides))
    return NavigationPublic.of(state)


@router.post(
    "/cancel",
    operation_id="cancel_navigation",
    response_model=NavigationPublic,
    responses=problems({503: ROBOT_UNAVAILABLE}),
)
async def cancel_navigation(runtime: RuntimeDep, _: Driver) -> NavigationPublic:
    """Cancel the mission; the robot stops."""
    return NavigationPublic.of(await runtime.submit(Cancel()))


@router.get("", operation_id="get_navigation", response_model=NavigationPublic)
async def get_navigation(runtime: RuntimeDep, _: Reader) -> NavigationPublic:
    """The mission's state; a final status (arrived, failed, cancelled) stays until the next."""
    return NavigationPublic.of(runtime.state())
