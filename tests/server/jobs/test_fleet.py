"""A hundred jobs through two consoles (one simulated robot each) sharing one queue, on SQLite
and on PostgreSQL: every job is delivered, and no job is carried twice."""

from __future__ import annotations

import asyncio
import itertools
from collections import Counter
from pathlib import Path
from typing import Any

from tests.server.jobs.conftest import auth, job_settings, running_console, states_of

JOBS = 100
#: even jobs shuttle a ↔ b, odd ones c ↔ d: a robot that keeps to one pair finds its next pickup
#: where it stands (a leg saved), one that does not drives there; either way each job is a job
ROUTES = [("a", "b"), ("c", "d"), ("b", "a"), ("d", "c")]


async def _record(app: Any, console: str, seen: list[tuple[str, int, str]]) -> None:
    async for message in app.state.runtime.subscribe():
        if message["type"] == "job":
            seen.append((console, message["job"]["id"], message["kind"]))


async def test_a_hundred_jobs_through_two_robots_none_lost_none_twice(
    database_url: str, tmp_path: Path, test_map: Path
) -> None:
    shared = {"database_url": database_url, "jobs_dwell_s": 0.2, "sim_speed": 1000}
    one = job_settings(tmp_path / "one", test_map, console_id="robot-1", **shared)
    two = job_settings(tmp_path / "two", test_map, console_id="robot-2", **shared)
    seen: list[tuple[str, int, str]] = []
    async with running_console(one) as (app1, c1), running_console(two) as (app2, c2):
        listeners = [asyncio.create_task(_record(app1, "robot-1", seen)),
                     asyncio.create_task(_record(app2, "robot-2", seen))]  # fmt: skip
        accepted: list[int] = []
        for i, (pickup, dropoff), client in zip(
            range(JOBS), itertools.cycle(ROUTES), itertools.cycle((c1, c2))
        ):
            body = {"pickup": pickup, "dropoff": dropoff, "payload_kg": i % 18,
                    "priority": (i // 2) % 3, "external_id": f"fleet-{i}"}  # fmt: skip
            r = await client.post("/api/v1/jobs", json=body, headers=auth("mes"))
            assert r.status_code == 201, r.text
            accepted.append(r.json()["id"])
        # the MES retries a few requests on the other console: still one job each
        for i in (0, 37, 99):
            body = {"pickup": "a", "dropoff": "b", "external_id": f"fleet-{i}"}
            r = await c2.post("/api/v1/jobs", json=body, headers=auth("mes"))
            assert r.status_code == 200 and r.json()["id"] == accepted[i]
        jobs: list[dict[str, Any]] = []
        for _ in range(6000):  # at most 120 s of wall time
            page = (await c1.get("/api/v1/jobs?limit=500", headers=auth("viewer"))).json()
            jobs = page["items"]
            if all(j["state"] in ("done", "failed", "cancelled") for j in jobs):
                break
            await asyncio.sleep(0.02)
        await asyncio.sleep(0.05)
        for listener in listeners:
            listener.cancel()
        delivered = (app1.state.jobs.dispatcher.completed, app2.state.jobs.dispatcher.completed)

    assert len(jobs) == JOBS and sorted(j["id"] for j in jobs) == sorted(accepted)
    assert Counter(j["state"] for j in jobs) == {"done": JOBS}
    first, second = delivered
    assert not set(first) & set(second) and sorted(first + second) == sorted(accepted)
    assert len(first) > 10 and len(second) > 10  # both robots worked
    for job in jobs:
        states = states_of(job)
        assert states.count("assigned") == 1 and states.count("done") == 1, job
        assert {h["robot"] for h in job["history"][1:]} == {job["robot"]}, job
    # every job's delivery was announced by the console whose robot carried it, once
    done_by = Counter((console, job_id) for console, job_id, kind in seen if kind == "done")
    assert sorted(job_id for _, job_id in done_by) == sorted(accepted)
    assert set(done_by.values()) == {1}
    robots = {j["id"]: j["robot"] for j in jobs}
    assert all(robots[job_id] == console for console, job_id in done_by)
