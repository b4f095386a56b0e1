import time

import pytest

from tests.server.api.conftest import SIM_SPEED, auth


@pytest.fixture
def planning() -> str:
    return "process"


async def test_the_loop_keeps_its_rate_while_a_slow_plan_runs(console) -> None:
    """RRT* in pure Python for 1.5 s: the loop must still tick at 10 Hz of simulated time."""
    app, client = console
    runtime = app.state.runtime
    ticks_before, wall_before = runtime.ticks, time.monotonic()
    slow = {"goal": {"x": 7.87, "y": 2.98}, "planner": "rrtstar",
            "options": {"iterations": 60000, "time_limit_s": 1.5, "seed": 3}}  # fmt: skip
    r = await client.post("/api/v1/navigation/goal", json=slow, headers=auth("operator"))
    wall = time.monotonic() - wall_before
    ticks = runtime.ticks - ticks_before
    assert r.status_code == 200, r.text
    assert wall > 0.5  # the plan really was slow
    expected = wall * SIM_SPEED * 10.0  # 10 Hz of simulated time
    assert ticks >= 0.8 * expected, (ticks, expected)
