"""Requests reach the navigator as they arrive; none hangs, none outlives its caller."""

from __future__ import annotations

import asyncio
import threading
from pathlib import Path
from typing import Any

import pytest

from core.errors import PlanningError, RobotLinkError
from core.geometry import Pose
from core.nav.config import ReplanRequest
from server.arcos.sim_world import empty_room
from server.runtime import (
    Cancel,
    GoTo,
    PlannerFailed,
    Runtime,
    RuntimeOptions,
    SetPose,
    Stop,
    Teleop,
)
from server.runtime import planning as planning_module
from tests.server.runtime.conftest import HOME, ScriptedRobot, until

GOAL = Pose(HOME.x + 4.0, HOME.y, 0.0)


async def test_a_goal_is_planned_and_taken_before_the_next_report(
    scripted: tuple[Runtime, ScriptedRobot],
) -> None:
    runtime, robot = scripted
    state = await runtime.submit(GoTo(GOAL, None, {"planner": "astar"}), timeout_s=20.0)
    # no report came since the first: the request and the plan were handled in between
    assert runtime.ticks == 1 and state.status == "moving"
    assert robot.sent == [(0.0, 0.0)]  # only the first tick's command so far
    robot.report()
    await until(lambda: runtime.ticks == 2, "the second tick")
    v, omega = robot.sent[-1]
    assert v != 0.0 or omega != 0.0  # the first report after the plan moves the robot


async def test_a_request_whose_caller_has_gone_is_dropped(tmp_path: Path) -> None:
    robot = ScriptedRobot()
    options = RuntimeOptions(planning="thread", link_timeout_s=60.0, stall_s=60.0)
    runtime = Runtime(robot, empty_room(), tmp_path, options=options, initial_pose=HOME)
    await runtime.start()
    try:
        # before the robot's first report requests wait (they need its pose): this caller
        # gives up meanwhile
        moved = Pose(HOME.x + 2.0, HOME.y, 0.0)
        with pytest.raises(TimeoutError):
            await runtime.submit(SetPose(moved), timeout_s=0.05)
        robot.report(3)
        await until(lambda: runtime.ticks == 3, "three ticks")
        after = runtime.localization().pose
        assert (after.x, after.y) == pytest.approx((HOME.x, HOME.y), abs=1e-9)
        assert await runtime.set_pose(moved) is not None  # a caller that waits is served
        assert runtime.localization().pose.x == pytest.approx(moved.x, abs=1e-9)
    finally:
        await runtime.stop()


async def test_requests_that_move_the_robot_are_refused_at_once_while_the_link_is_down(
    scripted: tuple[Runtime, ScriptedRobot],
) -> None:
    runtime, robot = scripted
    robot.down = "no SIP for 1.00 s"
    robot.report()  # wakes the loop, which finds the link down
    await until(lambda: not runtime.link_ok, "the link loss")
    for request in (GoTo(GOAL), Teleop(0.2, 0.0)):
        with pytest.raises(RobotLinkError, match=r"link is down \(no SIP for 1.00 s\).*retry"):
            await runtime.submit(request, timeout_s=5.0)
    # what stops the robot is still answered while the link is down, not left to time out
    state = await runtime.submit(Stop(), timeout_s=5.0)
    # the link loss failed the (idle) navigator, saying why, and the stop leaves that so
    assert state.status == "failed" and state.reason.startswith("robot link lost: no SIP"), (
        state.status,
        state.reason,
    )
    robot.down = None
    robot.report()
    await until(lambda: runtime.link_ok, "the link back")
    state = await runtime.submit(GoTo(GOAL, None, {"planner": "astar"}), timeout_s=20.0)
    assert state.status == "moving"


def counting_planner(
    monkeypatch: pytest.MonkeyPatch, fail_on: set[int], error: Exception
) -> list[int]:
    """Patch the worker's planner: the calls numbered in ``fail_on`` raise ``error``."""
    calls: list[int] = []
    real = planning_module.compute_plan

    def plan(request: ReplanRequest) -> Any:
        calls.append(len(calls) + 1)
        if len(calls) in fail_on:
            raise error
        return real(request)

    monkeypatch.setattr(planning_module, "compute_plan", plan)
    return calls


async def test_a_planner_crash_fails_the_mission_and_is_not_retried(
    scripted: tuple[Runtime, ScriptedRobot], monkeypatch: pytest.MonkeyPatch
) -> None:
    runtime, robot = scripted
    calls = counting_planner(monkeypatch, {1}, ValueError("index 9 is out of bounds"))
    with pytest.raises(PlannerFailed, match="ValueError: index 9 is out of bounds") as caught:
        await runtime.submit(GoTo(GOAL), timeout_s=20.0)
    assert isinstance(caught.value, PlanningError)
    robot.report(20)
    await until(lambda: runtime.ticks == 21, "twenty more ticks")
    state = runtime.state()
    assert state.status == "failed" and "ValueError" in state.reason
    assert calls == [1]


async def test_a_crash_in_a_replan_fails_the_mission_instead_of_replanning(
    scripted: tuple[Runtime, ScriptedRobot], monkeypatch: pytest.MonkeyPatch
) -> None:
    runtime, robot = scripted
    calls = counting_planner(monkeypatch, {2}, MemoryError("cannot allocate 40 GB"))
    await runtime.submit(GoTo(GOAL, None, {"planner": "astar"}), timeout_s=20.0)
    events: list[dict[str, Any]] = []
    seen = runtime.subscribe()

    async def listen() -> None:
        async for m in seen:
            if m["type"] == "event":
                events.append(m)

    listener = asyncio.ensure_future(listen())
    here = runtime.localization().pose
    await runtime.set_pose(Pose(here.x, here.y + 0.5, here.theta))  # the goal replans from there
    await until(lambda: runtime.state().status == "failed", "the failed mission")
    robot.report(20)
    await until(lambda: runtime.ticks == 21, "twenty more ticks")
    listener.cancel()
    assert calls == [1, 2]  # the crash was not retried
    assert "MemoryError: cannot allocate 40 GB" in runtime.state().reason
    assert any(e["kind"] == "planning" and "MemoryError" in e["detail"] for e in events)


async def test_cancelling_a_goal_ends_its_plan_and_answers_its_caller(
    scripted: tuple[Runtime, ScriptedRobot], monkeypatch: pytest.MonkeyPatch
) -> None:
    runtime, _ = scripted
    started, release = threading.Event(), threading.Event()

    def slow_plan(request: ReplanRequest) -> Any:
        started.set()
        release.wait(30.0)
        raise PlanningError("released")

    monkeypatch.setattr(planning_module, "compute_plan", slow_plan)
    goal = asyncio.ensure_future(runtime.submit(GoTo(GOAL), timeout_s=20.0))
    await until(started.is_set, "the plan to start")
    assert runtime.missions.planner.busy
    state = await runtime.submit(Cancel(), timeout_s=5.0)
    assert state.status == "cancelled"
    assert not runtime.missions.planner.busy
    answered = await asyncio.wait_for(goal, 5.0)  # the goal's caller does not wait for 30 s
    assert answered.status == "cancelled"
    release.set()
