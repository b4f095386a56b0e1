"""``POST /plan`` in the planning workers, with its own right (issue 12 item 2): a viewer may
not plan, an operator's plan comes from a worker process, a budget over its limit is refused
before any worker plans, the loop keeps its tick period while a long plan runs, and a plan
whose caller goes away ends its worker's search (a fresh worker, warm, takes its place)."""

from __future__ import annotations

import asyncio
import json
import os
import time
from typing import Any

import httpx
import pytest

from server.runtime import PLAN_SLOTS
from tests.server.api.conftest import TOKENS, auth
from tests.server.api.test_runtime_rate import ticks_per_s
from tests.server.runtime.conftest import until
from tests.server.runtime.test_planning import alive

BODY = {"start": {"x": 0.35, "y": 3.05}, "goal": {"x": 1.5, "y": 4.8}, "planner": "astar"}
#: The straight line from BODY's start to its goal (m): no path is shorter.
STRAIGHT_M = 2.094
#: RRT* on the courtyard keeps improving its path for 100 000 samples or 30 s: far past a test.
ENDLESS = {"start": {"x": 1.5, "y": 4.8}, "goal": {"x": 7.87, "y": 2.98}, "planner": "rrtstar",
           "options": {"iterations": 100_000, "time_limit_s": 30.0, "seed": 3}}  # fmt: skip


@pytest.fixture
def planning() -> str:
    return "process"  # as served: plans in worker processes


@pytest.fixture
def sim_speed() -> float:
    return 5.0  # 50 ticks/s: the loop is idle most of the time, so a gap means a block


async def test_a_viewer_may_not_plan_and_an_operators_plan_comes_from_a_worker(
    console: tuple[Any, httpx.AsyncClient],
) -> None:
    app, client = console
    runtime = app.state.runtime
    refused = await client.post("/api/v1/plan", json=BODY, headers=auth("viewer"))
    assert refused.status_code == 403, refused.text
    assert "role 'viewer' may not plan" in refused.json()["detail"]
    assert runtime.one_off.running == 0  # refused before any work

    workers = runtime.one_off.worker_pids  # started with the console, warm
    assert len(workers) == PLAN_SLOTS and os.getpid() not in workers
    assert not set(workers) & set(runtime.missions.planner.worker_pids)
    r = await client.post("/api/v1/plan", json=BODY, headers=auth("operator"))
    assert r.status_code == 200, r.text
    assert STRAIGHT_M <= r.json()["length_m"] <= 1.2 * STRAIGHT_M
    assert runtime.one_off.worker_pids == workers  # the plan was made in one of them


async def test_a_huge_budget_is_refused_naming_its_limit_before_a_worker_plans(
    console: tuple[Any, httpx.AsyncClient],
) -> None:
    app, client = console
    workers = app.state.runtime.one_off.worker_pids
    body = {**BODY, "planner": "rrt", "options": {"iterations": 300_000_000}}
    r = await client.post("/api/v1/plan", json=body, headers=auth("operator"))
    assert r.status_code == 422, r.text
    assert r.json()["kind"] == "InvalidOption"
    assert "iterations must be ≥ 1 and ≤ 200000 (its limit); got 300000000" in r.json()["detail"]
    assert app.state.runtime.one_off.running == 0
    assert app.state.runtime.one_off.worker_pids == workers  # none ended, none started


async def test_the_loop_keeps_its_tick_period_while_a_long_plan_runs(
    console: tuple[Any, httpx.AsyncClient],
) -> None:
    app, client = console
    runtime = app.state.runtime
    idle_rate = await ticks_per_s(runtime, 1.0)
    slow = {**ENDLESS, "options": {"iterations": 60_000, "time_limit_s": 1.5, "seed": 3}}
    t_start = time.monotonic()
    r = await client.post("/api/v1/plan", json=slow, headers=auth("operator"))
    t_end = time.monotonic()
    await asyncio.sleep(0.1)  # a loop that was blocked ticks only now
    assert r.status_code == 200, r.text
    assert t_end - t_start >= 1.5  # the plan used its time limit (a worker start on top)
    walls = [t_start, *(w for w in runtime.tick_wall_s if w >= t_start)]
    after = next(k for k, w in enumerate(walls) if w > t_end)
    gaps = [b - a for a, b in zip(walls[:after], walls[1 : after + 1], strict=True)]
    # the loop ticks tens of times a second here: a gap of half the watchdog's limit is a
    # block, and so is a rate under half the idle one (a plan in an API thread made 46 of 60)
    assert max(gaps) < runtime.options.stall_s / 2, max(gaps)
    assert after - 1 >= 0.5 * idle_rate * (t_end - t_start), (after - 1, idle_rate)


async def test_a_plan_whose_caller_goes_away_ends_its_workers_search(
    console: tuple[Any, httpx.AsyncClient],
) -> None:
    app, client = console
    runtime = app.state.runtime
    body = json.dumps(ENDLESS).encode()
    leave = asyncio.Event()
    sent: list[dict[str, Any]] = []
    delivered = False

    async def receive() -> dict[str, Any]:
        nonlocal delivered
        if not delivered:
            delivered = True
            return {"type": "http.request", "body": body, "more_body": False}
        await leave.wait()  # the caller closes its connection (it timed out, or was closed)
        return {"type": "http.disconnect"}

    async def send(message: dict[str, Any]) -> None:
        sent.append(message)

    scope = {
        "type": "http", "asgi": {"version": "3.0"}, "http_version": "1.1", "method": "POST",
        "scheme": "http", "path": "/api/v1/plan", "raw_path": b"/api/v1/plan",
        "query_string": b"", "root_path": "", "client": ("127.0.0.1", 50000),
        "server": ("localhost", 80),
        "headers": [(b"host", b"localhost"), (b"content-type", b"application/json"),
                    (b"content-length", str(len(body)).encode()),
                    (b"authorization", f"Bearer {TOKENS['operator']}".encode())],
    }  # fmt: skip
    call = asyncio.ensure_future(app(scope, receive, send))
    await until(lambda: runtime.one_off.busy_pids, "the plan's worker", polls=30_000)
    (searching,) = runtime.one_off.busy_pids
    idle = set(runtime.one_off.worker_pids) - {searching}
    await asyncio.sleep(1.0)  # the worker searches
    assert alive(searching) and runtime.one_off.running == 1 and not call.done()
    leave.set()
    await asyncio.wait_for(call, 10.0)
    await until(lambda: not alive(searching), "the searching process to end", polls=5000)
    assert runtime.one_off.running == 0 and runtime.one_off.busy_pids == ()
    assert all(m.get("status") != 200 for m in sent)
    fresh = set(runtime.one_off.worker_pids)
    assert len(fresh) == PLAN_SLOTS and searching not in fresh and idle <= fresh  # replaced

    again = await client.post("/api/v1/plan", json=BODY, headers=auth("operator"))
    assert again.status_code == 200, again.text  # the workers plan the next one
    assert searching not in runtime.one_off.worker_pids
