"""The loop never blocks on the disk or a map change, and a full disk only turns logging off."""

from __future__ import annotations

import asyncio
import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from core.geometry import Pose
from core.localization.base import Localizer, OdometryLocalizer
from core.maps.grid import OccupancyGrid
from core.nav.parts import ACTIVE
from server.arcos.sim_world import empty_room
from server.runtime import Cancel, GoTo, Runtime, RuntimeOptions, SetMap
from server.runtime import runs as runs_module
from tests.server.runtime.conftest import HOME, ScriptedRobot, until

GOAL = Pose(HOME.x + 4.0, HOME.y, 0.0)


def events_of(runtime: Runtime) -> tuple[list[dict[str, Any]], asyncio.Future[None]]:
    """Every event published from now on, and the task collecting them."""
    seen: list[dict[str, Any]] = []
    stream = runtime.subscribe()

    async def listen() -> None:
        async for m in stream:
            if m["type"] == "event":
                seen.append(m)

    return seen, asyncio.ensure_future(listen())


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs Linux's /dev/full")
async def test_a_full_disk_turns_the_run_log_off_with_an_event_and_the_mission_goes_on(
    scripted: tuple[Runtime, ScriptedRobot], monkeypatch: pytest.MonkeyPatch
) -> None:
    runtime, robot = scripted
    monkeypatch.setattr(runs_module, "new_run_id", lambda: "full-disk")
    (runtime.runs.directory / "full-disk.csv").symlink_to("/dev/full")  # writes say ENOSPC
    events, listener = events_of(runtime)
    await asyncio.sleep(0)
    await runtime.submit(GoTo(GOAL, None, {"planner": "astar"}), timeout_s=20.0)
    robot.report(120)
    await until(lambda: any(e["kind"] == "runlog" for e in events), "the run-log event")
    await until(lambda: runtime.ticks == 121, "120 more ticks")
    listener.cancel()
    (event,) = [e for e in events if e["kind"] == "runlog"]
    assert "No space left on device" in event["detail"] and "mission goes on" in event["detail"]
    # the mission goes on: still under way (the scripted robot never moves, so the navigator
    # may be replanning round what it takes for a contact), never failed by the disk
    state = runtime.state()
    assert state.status in ACTIVE, (state.status, state.reason)
    assert "log" not in state.reason


async def test_the_runtime_keeps_the_runs_its_options_say(tmp_path: Path) -> None:
    robot = ScriptedRobot()
    options = RuntimeOptions(planning="thread", link_timeout_s=60.0, stall_s=60.0, runs_keep=2)
    runtime = Runtime(robot, empty_room(), tmp_path, options=options, initial_pose=HOME)
    await runtime.start()
    try:
        robot.report()
        for k in range(4):
            await runtime.submit(GoTo(GOAL, None, {"planner": "astar"}), timeout_s=20.0)
            robot.report(3)
            await until(lambda k=k: runtime.ticks == 4 + 3 * k, "three ticks")
            await runtime.submit(Cancel())
    finally:
        await runtime.stop()  # waits for the writer thread
    runs = runtime.runs.list()
    assert len(runs) == 2 and all(r.status == "cancelled" and r.ticks >= 3 for r in runs)
    rows = (runtime.runs.directory / f"{runs[0].id}.csv").read_text().splitlines()
    header = rows[0].split(",")
    first = dict(zip(header, rows[1].split(","), strict=True))
    assert float(first["map_x_m"]) == pytest.approx(HOME.x, abs=1e-4)
    assert float(first["odom_x_m"]) == pytest.approx(0.0, abs=1e-4)  # the robot's own frame
    assert first["loc_status"] == "localized"


class SlowLocalizerFactory:
    """A localizer for a new map that takes ``build_s`` to make (a large likelihood field)."""

    def __init__(self, build_s: float) -> None:
        self.build_s = build_s

    def __call__(self, grid: OccupancyGrid, pose: Pose) -> Localizer:
        import time

        time.sleep(self.build_s)  # in the thread that prepares the map, never on the loop
        return OdometryLocalizer(pose)


async def test_the_loop_keeps_ticking_while_a_new_map_is_prepared(tmp_path: Path) -> None:
    robot = ScriptedRobot()
    options = RuntimeOptions(planning="thread", link_timeout_s=60.0, stall_s=60.0)
    runtime = Runtime(
        robot, empty_room(), tmp_path, options=options, initial_pose=HOME,
        localizer_factory=SlowLocalizerFactory(build_s=0.5),
    )  # fmt: skip
    await runtime.start()
    try:
        robot.report()
        await until(lambda: runtime.ticks == 1, "the first tick")
        new_map = OccupancyGrid.from_array(np.zeros((300, 300), dtype=bool), 0.1, name="big")
        change = asyncio.ensure_future(runtime.submit(SetMap(new_map), timeout_s=20.0))
        ticks_while = 0
        while not change.done():
            robot.report()
            await asyncio.sleep(0.01)
            ticks_while = runtime.ticks - 1
        await change
        # 0.5 s of preparation at one report per 10 ms: a blocked loop would tick at most once
        assert ticks_while >= 10, ticks_while
        assert runtime.grid is new_map and runtime.state().status == "idle"
    finally:
        await runtime.stop()
