"""Job leases, on SQLite and PostgreSQL: a console that stops renewing loses its job to another
console after the lease expires, the job resumes there from its current leg and is delivered
once; a console whose lease was taken is refused its next change and stops; a second console
with the same id cannot run the first one's job; an old database is migrated."""

from __future__ import annotations

import asyncio
import dataclasses
import datetime as dt
import logging
import sqlite3
import time
from pathlib import Path
from typing import Any

import psycopg
import pytest

from server.jobs.dispatcher import Dispatcher
from server.jobs.errors import LeaseHeld, LeaseLost
from server.jobs.factory import open_store
from server.jobs.migrations import CREATE_VERSIONS, MIGRATIONS
from server.jobs.models import JobSpec, Lease
from server.jobs.store import JobStore
from tests.server.jobs.conftest import auth, job_settings, running_console, states_of, wait_job

LEASE_S = 2.5  # ten heartbeats a lease: a slow stretch of a busy CI machine lapses none
HEARTBEAT_S = 0.25


def _open(database_url: str, tmp_path: Path) -> JobStore:
    return open_store(database_url, tmp_path)


def test_an_expired_lease_lets_another_console_resume_the_job_and_fences_the_first(
    database_url: str, tmp_path: Path
) -> None:
    store = _open(database_url, tmp_path)
    first, second = Lease(10.0), Lease(10.0)
    job, _ = store.create(JobSpec("a", "b", 4.0))
    store.claim("robot-1", 1000.0, first)
    for state in ("to_pickup", "loading", "to_dropoff"):
        store.transition(job.id, state, robot="robot-1", lease=first, now_s=1001.0)
    # renewed at 1005: held until 1015
    assert store.renew(first, 1005.0) == [job.id]
    takeable, held = store.resumable("robot-2", second, 1014.9)
    assert takeable == [] and held == []  # not robot-2's, not expired
    with pytest.raises(LeaseHeld, match="held by a running console named 'robot-1'"):
        store.take_over(job.id, "robot-2", second, "", 1014.9)
    takeable, _ = store.resumable("robot-2", second, 1015.0)
    assert [j.id for j in takeable] == [job.id]
    taken = store.take_over(job.id, "robot-2", second, "", 1015.0)
    assert (taken.state, taken.robot, taken.lease_generation) == ("to_dropoff", "robot-2", 2)
    assert taken.lease_expires_s == 1025.0 and taken.held_by(second)
    assert taken.history[-1].detail == (
        "taken over by robot-2 from robot-1, whose lease expired (was to_dropoff)"
    )
    # the first console wakes up and tries to go on: refused, and told who holds the job now
    with pytest.raises(LeaseLost, match="robot-2 holds it now .lease generation 2."):
        store.transition(job.id, "unloading", robot="robot-1", lease=first, now_s=1016.0)
    assert store.renew(first, 1016.0) == []  # its heartbeat renews nothing
    assert store.get(job.id).state == "to_dropoff"
    store.close()


def test_a_second_console_with_the_same_id_cannot_take_a_live_job(
    database_url: str, tmp_path: Path
) -> None:
    store = _open(database_url, tmp_path)
    running, twin = Lease(10.0), Lease(10.0)
    job, _ = store.create(JobSpec("a", "b"))
    store.claim("robot-1", 1000.0, running)
    takeable, held = store.resumable("robot-1", twin, 1001.0)
    assert takeable == [] and [j.id for j in held] == [job.id]
    with pytest.raises(LeaseHeld, match="for another 9.0 s"):
        store.take_over(job.id, "robot-1", twin, "after a restart", 1001.0)
    with pytest.raises(LeaseLost):
        store.transition(job.id, "to_pickup", robot="robot-1", lease=twin, now_s=1001.0)
    # a clean stop releases the lease: the same id resumes at once, another id still waits
    store.release(running)
    assert [j.id for j in store.resumable("robot-1", twin, 1001.0)[0]] == [job.id]
    assert store.resumable("robot-2", Lease(10.0), 1001.0) == ([], [])
    resumed = store.take_over(job.id, "robot-1", twin, "after a restart", 1001.0)
    assert resumed.history[-1].detail == "resumed on robot-1 after a restart (was assigned)"
    assert resumed.state == "to_pickup" and resumed.lease_generation == 2
    store.close()


def _version_1_database(database_url: str) -> float:
    """Make the schema of carga's first version with one job in progress; the time it did."""
    first = MIGRATIONS[0]
    row = (
        "INSERT INTO jobs (pickup, dropoff, payload_kg, priority, state, robot, created_s, "
        "updated_s) VALUES ('a', 'b', 1.0, 0, 'to_dropoff', 'robot-1', 1.0, 1.0)"
    )
    version = "INSERT INTO schema_migrations VALUES (1, 'jobs and their history', 1.0)"

    if database_url.startswith("sqlite:///"):
        path = Path(database_url.removeprefix("sqlite:///"))
        path.parent.mkdir(parents=True, exist_ok=True)
        with sqlite3.connect(path) as conn:
            for statement in (CREATE_VERSIONS, *first.sqlite, row, version):
                conn.execute(statement)
    else:
        with psycopg.connect(database_url, autocommit=True) as pg:
            for statement in (CREATE_VERSIONS, *first.postgresql, row, version):
                pg.execute(statement)
    return time.time()


def test_an_old_database_gains_leases_with_a_grace_for_its_consoles(
    database_url: str, tmp_path: Path
) -> None:
    made_s = _version_1_database(database_url)
    store = _open(database_url, tmp_path)
    opened_s = time.time()
    (job,) = store.in_progress("robot-1")
    assert job.lease_token is None and job.lease_generation == 0
    assert made_s + 299.0 <= job.lease_expires_s <= opened_s + 301.0  # five minutes' grace
    # its own console resumes it at once, another only after the grace
    assert [j.id for j in store.resumable("robot-1", Lease(5.0))[0]] == [job.id]
    assert store.resumable("robot-2", Lease(5.0)) == ([], [])
    store.close()


# -- two running consoles ---------------------------------------------------------------


async def _short_leases(app: Any) -> Dispatcher:
    """Give the console a dispatcher with short leases (the settings keep the defaults)."""
    jobs = app.state.jobs
    await jobs.dispatcher.stop()
    options = dataclasses.replace(jobs.dispatcher.options, lease_s=LEASE_S,
                                  heartbeat_s=HEARTBEAT_S)  # fmt: skip
    jobs.dispatcher = Dispatcher(jobs.store, app.state.runtime, jobs.events, options)
    jobs.dispatcher.start()
    return jobs.dispatcher


def _kill(dispatcher: Dispatcher, heartbeat_only: bool = False) -> None:
    """Stop a dispatcher the way a crash does: no release, no clean shutdown."""
    keeper = dispatcher._keeper
    assert keeper._task is not None and dispatcher._task is not None
    keeper._task.cancel()
    keeper._task = None
    if not heartbeat_only:
        dispatcher._task.cancel()
        dispatcher._task = None


async def test_a_console_killed_for_good_loses_its_job_to_the_other_which_delivers_it(
    database_url: str, tmp_path: Path, test_map: Path
) -> None:
    shared = {"database_url": database_url}
    one = job_settings(tmp_path / "one", test_map, console_id="robot-1",
                       jobs_auto_confirm=False, **shared)  # fmt: skip
    two = job_settings(tmp_path / "two", test_map, console_id="robot-2", **shared)
    async with running_console(one) as (app1, c1), running_console(two) as (app2, c2):
        await app2.state.jobs.dispatcher.stop()  # robot-2 takes nothing until robot-1 dies
        first = await _short_leases(app1)
        r = await c1.post("/api/v1/jobs", json={"pickup": "a", "dropoff": "b", "payload_kg": 5},
                          headers=auth("mes"))  # fmt: skip
        assert r.status_code == 201, r.text
        job_id = r.json()["id"]
        await wait_job(c1, job_id, {"loading"})
        await c1.post(f"/api/v1/jobs/{job_id}/confirm", headers=auth("mes"))
        await wait_job(c1, job_id, {"unloading"})  # the load is on robot-1, at b
        await asyncio.sleep(3 * HEARTBEAT_S)  # renewed a few times meanwhile
        _kill(first)
        lease_end_s = app1.state.jobs.store.get(job_id).lease_expires_s
        second = await _short_leases(app2)
        done = await wait_job(c2, job_id, {"done", "failed", "cancelled"})
        assert (first.completed, second.completed) == ([], [job_id])

    assert done["state"] == "done" and done["robot"] == "robot-2"
    notes = [h["detail"] for h in done["history"]]
    takeover = notes.index(
        "taken over by robot-2 from robot-1, whose lease expired (was unloading)"
    )
    assert states_of(done)[takeover:] == ["to_dropoff", "unloading", "done"]  # its current leg
    assert states_of(done).count("done") == 1 and states_of(done).count("assigned") == 1
    assert {h["robot"] for h in done["history"][1:takeover]} == {"robot-1", None}  # None: confirm
    assert {h["robot"] for h in done["history"][takeover:]} == {"robot-2"}
    assert _times_s(done)[takeover] >= lease_end_s  # not taken before the lease ran out


async def test_a_console_whose_lease_was_taken_stops_its_robot_and_says_why(
    database_url: str, tmp_path: Path, test_map: Path, caplog: pytest.LogCaptureFixture
) -> None:
    shared = {"database_url": database_url, "jobs_auto_confirm": False}
    one = job_settings(tmp_path / "one", test_map, console_id="robot-1", **shared)
    two = job_settings(tmp_path / "two", test_map, console_id="robot-2", **shared)
    async with running_console(one) as (app1, c1), running_console(two) as (app2, c2):
        await app2.state.jobs.dispatcher.stop()
        first = await _short_leases(app1)
        r = await c1.post("/api/v1/jobs", json={"pickup": "a", "dropoff": "b"},
                          headers=auth("mes"))  # fmt: skip
        assert r.status_code == 201, r.text
        job_id = r.json()["id"]
        await wait_job(c1, job_id, {"loading"})
        # robot-1's heartbeat freezes while its dispatcher goes on waiting for the confirm
        _kill(first, heartbeat_only=True)
        with caplog.at_level(logging.WARNING, "carga.jobs"):
            second = await _short_leases(app2)
            for _ in range(500):
                job = app2.state.jobs.store.get(job_id)
                if job.robot == "robot-2" and first.current is None:
                    break
                await asyncio.sleep(0.02)
        assert first.current is None  # robot-1 dropped the job
        assert any(
            f"job {job_id} was taken over by robot-2 (lease generation 2)" in rec.getMessage()
            for rec in caplog.records
        ), [rec.getMessage() for rec in caplog.records]
        await wait_job(c2, job_id, {"loading"})
        for dwell in ("loading", "unloading"):
            await wait_job(c2, job_id, {dwell})
            await c2.post(f"/api/v1/jobs/{job_id}/confirm", headers=auth("mes"))
        done = await wait_job(c2, job_id, {"done"})
        assert (first.completed, second.completed) == ([], [job_id])
    assert states_of(done).count("done") == 1


async def test_two_consoles_with_one_id_never_both_run_a_job(
    database_url: str, tmp_path: Path, test_map: Path
) -> None:
    shared = {"database_url": database_url, "jobs_auto_confirm": False, "console_id": "robot-1"}
    one = job_settings(tmp_path / "one", test_map, **shared)
    twin = job_settings(tmp_path / "twin", test_map, **shared)
    async with running_console(one) as (app1, c1), running_console(twin) as (app2, _):
        await app2.state.jobs.dispatcher.stop()
        first = await _short_leases(app1)
        r = await c1.post("/api/v1/jobs", json={"pickup": "a", "dropoff": "b"},
                          headers=auth("mes"))  # fmt: skip
        assert r.status_code == 201, r.text
        job_id = r.json()["id"]
        await wait_job(c1, job_id, {"loading"})
        events: list[str] = []

        async def listen() -> None:
            async for message in app2.state.runtime.subscribe():
                if message["type"] == "event" and message.get("kind") == "dispatch":
                    events.append(message["detail"])

        listener = asyncio.create_task(listen())
        second = await _short_leases(app2)
        r = await c1.post("/api/v1/jobs", json={"pickup": "c", "dropoff": "d"},
                          headers=auth("mes"))  # fmt: skip
        waiting_id = r.json()["id"]
        await asyncio.sleep(4 * LEASE_S)  # several leases long: the twin must keep off
        listener.cancel()
        held = app1.state.jobs.store.get(job_id)
        assert held.held_by(first.lease) and held.lease_generation == 1
        assert held.state == "loading" and second.current is None
        assert app1.state.jobs.store.get(waiting_id).state == "queued"  # no new job either
        assert len(events) == 1 and "two consoles share this id" in events[0], events
        assert f"job {job_id} (loading)" in events[0]
        for dwell in ("loading", "unloading"):
            await wait_job(c1, job_id, {dwell})
            await c1.post(f"/api/v1/jobs/{job_id}/confirm", headers=auth("mes"))
        done = await wait_job(c1, job_id, {"done"})
        assert first.completed == [job_id] and job_id not in second.completed
    assert states_of(done).count("assigned") == 1 and states_of(done).count("done") == 1


def _times_s(job: dict[str, Any]) -> list[float]:
    """The Unix seconds of a job's history entries."""
    return [dt.datetime.fromisoformat(h["at"]).timestamp() for h in job["history"]]
