"""The planning worker: a cancelled search in a worker process ends with that process, and
a fresh worker plans the next request."""

from __future__ import annotations

import asyncio
import os

import numpy as np

from core.errors import CargaError
from core.geometry import Pose
from core.maps.grid import OccupancyGrid
from core.nav.config import ReplanRequest
from core.planning import PlanResult
from server.runtime.planning import PlanWorker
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
