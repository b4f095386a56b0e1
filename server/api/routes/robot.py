"""The robot: its state, stop, emergency stop, reset, and tele-operation with a dead-man."""

from __future__ import annotations

import math

from fastapi import APIRouter

from server.api.deps import Driver, Reader, RuntimeDep
from server.api.problems import ROBOT_UNAVAILABLE, problems
from server.api.schemas import PoseOut, RobotPublic, TeleopRequest
from server.runtime import EStop, Reset, Runtime, Stop, Teleop

router = APIRouter(prefix="/robot", tags=["robot"])

_UNAVAILABLE = problems({503: ROBOT_UNAVAILABLE})


def _public(runtime: Runtime) -> RobotPublic:
    obs = runtime.observation
    return RobotPublic(
        connected=runtime.link_ok,
        estopped=runtime.estopped,
        t_s=obs.t_s if obs else None,
        pose=PoseOut.of(obs.pose) if obs else None,
        v_mps=obs.v_mps if obs else None,
        omega_radps=obs.omega_radps if obs else None,
        left_mps=obs.left_mps if obs else None,
        right_mps=obs.right_mps if obs else None,
        battery_v=obs.battery_v if obs else None,
        stalled=obs.stalled if obs else None,
        sonar_m=[r if math.isfinite(r) else None for r in obs.sonar_ranges_m] if obs else [],
    )


@router.get("", operation_id="get_robot", response_model=RobotPublic)
async def get_robot(runtime: RuntimeDep, _: Reader) -> RobotPublic:
    """The robot's latest report."""
    return _public(runtime)


@router.post("/stop", operation_id="stop_robot", response_model=RobotPublic, responses=_UNAVAILABLE)
async def stop_robot(runtime: RuntimeDep, _: Driver) -> RobotPublic:
    """Stop the robot and end any mission."""
    await runtime.submit(Stop())
    return _public(runtime)


@router.post(
    "/estop", operation_id="estop_robot", response_model=RobotPublic, responses=_UNAVAILABLE
)
async def estop_robot(runtime: RuntimeDep, _: Reader) -> RobotPublic:
    """Emergency stop: motors off until ``POST /robot/reset``. Any role may press it."""
    await runtime.submit(EStop())
    return _public(runtime)


@router.post(
    "/reset", operation_id="reset_robot", response_model=RobotPublic, responses=_UNAVAILABLE
)
async def reset_robot(runtime: RuntimeDep, _: Driver) -> RobotPublic:
    """Clear an emergency stop."""
    await runtime.submit(Reset())
    return _public(runtime)


@router.post(
    "/teleop", operation_id="teleop_robot", response_model=RobotPublic, responses=_UNAVAILABLE
)
async def teleop_robot(body: TeleopRequest, runtime: RuntimeDep, _: Driver) -> RobotPublic:
    """Drive directly for ``hold_s``; send again before it runs out to keep moving."""
    await runtime.submit(Teleop(body.v_mps, body.omega_radps, body.hold_s))
    return _public(runtime)
