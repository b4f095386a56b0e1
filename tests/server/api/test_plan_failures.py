"""``POST /plan`` never ends in an unhandled exception or an endless wait (issue 12 item 2):
a planner failure carga has no name for is a problem naming it, and plans beyond the slots
are refused at once."""

from __future__ import annotations

import asyncio
import threading
from typing import Any

import pytest

from server.api.problems import PROBLEM_MEDIA_TYPE
from server.runtime import PLAN_SLOTS
from server.runtime import planning as planning_module
from tests.server.api.conftest import auth

BODY = {"start": {"x": 0.35, "y": 3.05}, "goal": {"x": 1.5, "y": 4.8}, "planner": "astar"}
#: The straight line from BODY's start to its goal (m): no path is shorter.
STRAIGHT_M = 2.094


@pytest.mark.parametrize(
    ("error", "says"),
    [
        (ValueError("heading table has 0 bins"), "failed with ValueError: heading table has 0"),
        (
            MemoryError("cannot allocate 9 GB"),
            "ran out of memory (MemoryError: cannot allocate 9 GB); lower options.iterations",
        ),
        (ZeroDivisionError("division by zero"), "failed with ZeroDivisionError"),
    ],
)
async def test_a_planner_failure_is_a_500_problem_that_names_it(
    console: Any, monkeypatch: pytest.MonkeyPatch, error: BaseException, says: str
) -> None:
    _, client = console

    def failing_plan(*_: Any, **__: Any) -> Any:
        raise error

    monkeypatch.setattr(planning_module, "plan", failing_plan)  # the worker's planner (a thread)
    r = await client.post("/api/v1/plan", json=BODY, headers=auth("operator"))
    assert r.status_code == 500, r.text
    assert r.headers["content-type"] == PROBLEM_MEDIA_TYPE
    problem = r.json()
    assert (problem["kind"], problem["status"], problem["instance"]) == (
        "PlannerFailed", 500, "/api/v1/plan")  # fmt: skip
    assert says in problem["detail"] and "'astar'" in problem["detail"]
    assert "Traceback" not in r.text
    monkeypatch.undo()  # the console plans again after a failure
    ok = await client.post("/api/v1/plan", json=BODY, headers=auth("operator"))
    assert ok.status_code == 200, ok.text
    assert STRAIGHT_M <= ok.json()["length_m"] <= 1.2 * STRAIGHT_M


async def test_plans_beyond_the_slots_are_refused_at_once_and_the_slots_come_back(
    console: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    _, client = console
    release, started = threading.Event(), threading.Semaphore(0)
    real_plan = planning_module.plan

    def held_plan(*args: Any, **kwargs: Any) -> Any:
        started.release()
        release.wait(10.0)
        return real_plan(*args, **kwargs)

    monkeypatch.setattr(planning_module, "plan", held_plan)
    held = [
        asyncio.create_task(client.post("/api/v1/plan", json=BODY, headers=auth("operator")))
        for _ in range(PLAN_SLOTS)
    ]
    for _ in range(PLAN_SLOTS):
        assert await asyncio.to_thread(started.acquire, True, 10.0)
    refused = await client.post("/api/v1/plan", json=BODY, headers=auth("operator"))
    assert refused.status_code == 503 and refused.json()["kind"] == "Unavailable"
    assert f"{PLAN_SLOTS} plans are being made" in refused.json()["detail"]
    release.set()
    assert [(await t).status_code for t in held] == [200] * PLAN_SLOTS
    again = await client.post("/api/v1/plan", json=BODY, headers=auth("operator"))
    assert again.status_code == 200, again.text
