"""The planning workers: a cancelled search in a worker process ends with that process, and
a fresh worker plans the next request; a one-off plan whose worker dies is a PlannerFailed."""

from __future__ import annotations

import asyncio
import os
import signal

import numpy as np
import pytest

from core.errors import CargaError, NoPath
from core.geometry import Pose
from core.maps.grid import OccupancyGrid
from core.nav.config import ReplanRequest
from core.planning import PlanResult
from server.runtime.planning import OneOffPlans, PlannerFailed, PlanQuery, PlanWorker
from tests.server.runtime.conftest import until


def open_room() -> OccupancyGrid:
    """An empty 10 m room at 0.1 m."""
    cells = np.zeros((100, 100), dtype=bool)
    cells[0, :] = cells[-1, :] = cells[:, 0] = cells[:, -1] = True
    return OccupancyGrid.from_array(cells, 0.1)


def request(grid: OccupancyGrid, planner: str, **options: object) -> ReplanRequest:
    return ReplanRequest(grid, Pose(2.0, 5.0, 0.0), Pose(8.0, 5.0, 0.0), planner, options, "goal")


def alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


async def test_cancelling_a_search_ends_its_worker_process_and_a_new_one_plans() -> None:
    worker = PlanWorker("process")
    await worker.start()
    try:
        outcomes: list[tuple[PlanResult | CargaError, bool]] = []
        # RRT* keeps improving its path for 100 000 iterations or 30 s: far past this test
        endless = request(open_room(), "rrtstar", iterations=100_000, time_limit_s=30.0)
        worker.plan(endless, lambda result, crashed: outcomes.append((result, crashed)))
        (searching,) = worker.worker_pids
        await asyncio.sleep(0.3)
        assert worker.busy and alive(searching)
        assert worker.cancel()
        await until(lambda: not alive(searching), "the searching process to end", polls=5000)
        worker.plan(request(open_room(), "astar"), lambda r, c: outcomes.append((r, c)))
        await until(lambda: bool(outcomes), "the next plan", polls=60_000)
        ((result, crashed),) = outcomes  # the cancelled search never reported
        assert isinstance(result, PlanResult) and not crashed
        assert 6.0 <= result.length_m <= 6.5  # straight across the open room
        assert searching not in worker.worker_pids
    finally:
        await worker.close()


def query(grid: OccupancyGrid, planner: str, **options: object) -> PlanQuery:
    return PlanQuery(grid, (2.0, 5.0, 0.0), (8.0, 5.0, 0.0), planner, options)


async def test_a_one_off_plan_whose_worker_dies_is_a_planner_failure_and_the_next_plans() -> None:
    plans = OneOffPlans("process", slots=1)
    try:
        endless = asyncio.ensure_future(
            plans.plan(query(open_room(), "rrtstar", iterations=100_000, time_limit_s=30.0))
        )
        await until(lambda: plans.worker_pids, "the worker", polls=30_000)
        (searching,) = plans.worker_pids
        await asyncio.sleep(0.5)
        os.kill(searching, signal.SIGKILL)  # a crash in a compiled kernel, the OOM killer
        with pytest.raises(PlannerFailed, match="the planning worker died while 'rrtstar'"):
            await asyncio.wait_for(endless, 10.0)
        assert plans.running == 0
        walled = open_room().cells.copy()
        walled[:, 50] = True  # a wall across the room: no path, the planner's own error
        with pytest.raises(NoPath):
            await plans.plan(query(OccupancyGrid.from_array(walled, 0.1), "astar"))
        (worker,) = plans.worker_pids
        result = await plans.plan(query(open_room(), "astar"))
        assert 6.0 <= result.length_m <= 6.5 and plans.worker_pids == (worker,)
        assert worker != searching  # a fresh worker; a NoPath did not end it
    finally:
        await plans.close()
