"""A runtime on a robot whose reports come only when the test sends them."""

from __future__ import annotations

import asyncio
from collections.abc import AsyncIterator
from pathlib import Path

import pytest

from core.errors import RobotLinkError
from core.geometry import Pose
from core.messages import Observation
from server.arcos.sim_world import empty_room
from server.robots import Robot
from server.runtime import Runtime, RuntimeOptions

#: Where the scripted robot stands in the empty 20 m room.
HOME = Pose(3.0, 3.0, 0.0)


class ScriptedRobot(Robot):
    """Reports when :meth:`report` says so; records every command; its link can be cut."""

    def __init__(self) -> None:
        self._reports: asyncio.Queue[Observation] = asyncio.Queue()
        self.sent: list[tuple[float, float]] = []
        self.stops = 0
        self.down: str | None = None  # why the link is down
        self.t_s = 0.0
        self._latest: Observation | None = None

    def report(self, n: int = 1) -> None:
        """Send ``n`` reports of a robot standing at the odometric origin."""
        for _ in range(n):
            self.t_s += self.cycle_s
            self._latest = Observation(self.t_s, Pose(), sonar_ranges_m=(float("inf"),) * 16)
            self._reports.put_nowait(self._latest)

    async def connect(self) -> None:
        return None

    @property
    def link_up(self) -> bool:
        return self.down is None

    @property
    def state(self) -> Observation | None:
        return self._latest

    async def observations(self) -> AsyncIterator[Observation]:  # pragma: no cover - unused
        while True:
            yield await self._reports.get()

    async def next_observation(self, timeout_s: float = 2.0) -> Observation:
        if self.down is not None:
            raise RobotLinkError(self.down)
        try:
            return await asyncio.wait_for(self._reports.get(), timeout_s)
        except TimeoutError:
            raise RobotLinkError(f"no report within {timeout_s:g} s") from None

    async def drive(self, v_mps: float, omega_radps: float) -> None:
        if self.down is not None:
            raise RobotLinkError(self.down)
        self.sent.append((v_mps, omega_radps))

    async def set_wheels(self, left_mps: float, right_mps: float) -> None:
        self.sent.append(((left_mps + right_mps) / 2, 0.0))

    async def stop(self) -> None:
        self.stops += 1

    async def estop(self) -> None:
        self.stops += 1

    async def close(self) -> None:
        return None


async def until(check: object, what: str, polls: int = 4000) -> None:
    """Yield to the loop until ``check()`` holds (a bounded number of 1 ms polls)."""
    for _ in range(polls):
        if check():  # type: ignore[operator]
            return
        await asyncio.sleep(0.001)
    raise AssertionError(f"never happened: {what}")


@pytest.fixture
async def scripted(tmp_path: Path) -> AsyncIterator[tuple[Runtime, ScriptedRobot]]:
    """A started runtime (planning in a thread) that has had one report."""
    robot = ScriptedRobot()
    options = RuntimeOptions(planning="thread", link_timeout_s=60.0, stall_s=60.0)
    runtime = Runtime(robot, empty_room(), tmp_path, options=options, initial_pose=HOME)
    await runtime.start()
    try:
        robot.report()
        await until(lambda: runtime.ticks == 1, "the first tick")
        yield runtime, robot
    finally:
        await runtime.stop()
