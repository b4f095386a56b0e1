import asyncio
import time
from typing import Any

import httpx
import pytest

from server.runtime import Runtime
from tests.server.api.conftest import auth


@pytest.fixture
def planning() -> str:
    return "process"


@pytest.fixture
def sim_speed() -> float:
    # 50 ticks/s leave the loop idle most of the time, so a slower rate during planning can
    # only mean that planning blocks it (on 2 cores the planner takes one of them)
    return 5.0


async def ticks_per_s(runtime: Runtime, seconds: float) -> float:
    """The loop's ticks per wall second over the next ``seconds``."""
    t0, n0 = time.monotonic(), runtime.ticks
    await asyncio.sleep(seconds)
    return (runtime.ticks - n0) / (time.monotonic() - t0)


async def test_the_loop_keeps_its_rate_while_a_slow_plan_runs(
    console: tuple[Any, httpx.AsyncClient],
) -> None:
    """RRT* in pure Python for 1.5 s: the loop must tick as fast as it does with no plan.

    The rate is compared with the rate just after, on the same machine, so the test says
    whether planning blocks the loop, whatever else the machine is doing. Not just before: the
    console's start (its workers warming up) can stall the loop, and the simulated robot then
    makes up the reports it missed, so the second after the start ticks faster than the loop's
    rate (73-79 against 50 per second in two fresh-clone runs).
    """
    app, client = console
    runtime = app.state.runtime
    ticks_before, wall_before = runtime.ticks, time.monotonic()
    slow = {"goal": {"x": 7.87, "y": 2.98}, "planner": "rrtstar",
            "options": {"iterations": 60000, "time_limit_s": 1.5, "seed": 3}}  # fmt: skip
    r = await client.post("/api/v1/navigation/goal", json=slow, headers=auth("operator"))
    wall = time.monotonic() - wall_before
    planning_rate = (runtime.ticks - ticks_before) / wall
    assert r.status_code == 200, r.text  # RRT* finds a path within its time limit
    assert wall > 0.5  # the plan really was slow
    idle_rate = await ticks_per_s(runtime, 1.0)  # driving the goal: no plan runs
    assert planning_rate >= 0.7 * idle_rate, (planning_rate, idle_rate)
