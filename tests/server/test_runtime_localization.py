"""The runtime's pose source: the navigator's localizer, a set pose through the request queue."""

from __future__ import annotations

import asyncio
import math
from collections.abc import AsyncIterator
from pathlib import Path

import pytest

from core.geometry import Pose
from core.localization.base import OdometryLocalizer, PoseSpread
from core.nav.lost import LOST_TURN_RATE_RADPS
from server.arcos.sim_world import build_simulated_robot, empty_room
from server.robots import SimFirmware, SimRobot
from server.runtime import EventMessage, GoTo, Runtime, RuntimeOptions, from_wire
from tests.core.nav.test_localization import ScriptedLocalizer


async def ticks(runtime: Runtime, n: int) -> None:
    """Wait until the loop has ticked ``n`` more times."""
    target = runtime.ticks + n
    for _ in range(2000):
        if runtime.ticks >= target:
            return
        await asyncio.sleep(0.005)
    raise AssertionError("the loop did not tick")


@pytest.fixture
async def started(request: pytest.FixtureRequest, tmp_path: Path) -> AsyncIterator[Runtime]:
    body, start = build_simulated_robot()
    robot = SimRobot(SimFirmware(body, start), speed=25.0)
    make = getattr(request, "param", None)  # a localizer factory of the start pose
    localizer = make(start) if make is not None else None
    runtime = Runtime(
        robot,
        empty_room(),  # the default firmware's map
        tmp_path,
        options=RuntimeOptions(planning="thread"),
        initial_pose=start,
        localizer=localizer,
    )
    await runtime.start()
    try:
        await ticks(runtime, 2)
        yield runtime
    finally:
        await runtime.stop()


async def test_by_default_the_runtime_reckons_from_its_initial_pose(started: Runtime) -> None:
    assert isinstance(started.nav.localizer, OdometryLocalizer)
    start = started.robot.true_pose  # type: ignore[attr-defined]
    obs = started.observation
    assert obs is not None and math.dist((obs.pose.x, obs.pose.y), (start.x, start.y)) < 1e-6
    assert started.localization().status == "localized"


async def test_a_set_pose_goes_through_the_loop_and_moves_the_map_pose(started: Runtime) -> None:
    here = started.localization().pose
    wanted = Pose(here.x + 1.0, here.y - 0.5, here.theta + 0.3)
    estimate = await started.set_pose(wanted, PoseSpread(0.1, 0.05))
    assert math.dist((estimate.pose.x, estimate.pose.y), (wanted.x, wanted.y)) < 1e-9
    assert math.isclose(estimate.std_xy_m, 0.1, rel_tol=1e-9)
    await ticks(started, 3)
    obs = started.observation
    assert obs is not None and math.dist((obs.pose.x, obs.pose.y), (wanted.x, wanted.y)) < 0.02


async def test_a_set_pose_during_a_goal_replans_from_it(started: Runtime) -> None:
    here = started.localization().pose
    await started.submit(GoTo(Pose(here.x + 3.0, here.y, 0.0)))
    await ticks(started, 10)
    moved = Pose(here.x, here.y + 0.5, here.theta)
    await started.set_pose(moved)
    for _ in range(200):  # the replan is made by the worker thread
        path = started.nav.path
        if started.nav.status == "moving" and path is not None:
            if math.dist(path[0, :2], (moved.x, moved.y)) < 0.3:
                break
        await ticks(started, 1)
    assert started.nav.status == "moving" and started.nav.replans >= 1
    assert path is not None and math.dist(path[0, :2], (moved.x, moved.y)) < 0.3


def lost_after_20(start: Pose) -> ScriptedLocalizer:
    return ScriptedLocalizer(lost_calls=range(20, 10**9), frame=start)


@pytest.mark.parametrize("started", [lost_after_20], indirect=True)
async def test_a_lost_robot_is_stopped_by_the_runtime_and_keeps_its_mission(
    started: Runtime,
) -> None:
    here = started.localization().pose
    events: list[EventMessage] = []

    async def listen() -> None:
        async for wire in started.subscribe():
            message = from_wire(wire)
            if isinstance(message, EventMessage):
                events.append(message)

    listener = asyncio.ensure_future(listen())
    await started.submit(GoTo(Pose(here.x + 3.0, here.y, 0.0)))
    await ticks(started, 40)
    listener.cancel()
    state = started.state()
    assert state.status == "moving" and state.zone == "lost"  # the mission (and job) waits
    assert state.localization is not None and state.localization.status == "lost"
    (lost,) = [e for e in events if e.kind == "lost"]
    assert "localization lost" in lost.detail and "robot stopped" in lost.detail
    tick = started.last_tick
    assert tick is not None and tick.localization is not None
    assert tick.localization.status == "lost" and tick.zone == "lost"
    # stopped, and turning on the spot no faster than the lost turn's rate to gather evidence
    assert tick.cmd.v_mps == 0.0
    assert abs(tick.cmd.omega_radps) <= LOST_TURN_RATE_RADPS + 1e-9
