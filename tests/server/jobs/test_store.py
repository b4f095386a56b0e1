"""The job store against SQLite and a real PostgreSQL server: idempotent creation, queue
order, exclusive claims under concurrency, guarded transitions, filters, migrations."""

from __future__ import annotations

import threading
from collections.abc import Iterator
from pathlib import Path

import pytest

from server.jobs.errors import JobConflict, JobNotFound, JobStoreUnavailable
from server.jobs.factory import open_store
from server.jobs.migrations import latest_version
from server.jobs.models import JobSpec, JobState
from server.jobs.store import JobFilter, JobStore


@pytest.fixture
def store(database_url: str, tmp_path: Path) -> Iterator[JobStore]:
    s = open_store(database_url, tmp_path)
    yield s
    s.close()


def test_an_external_id_names_one_job(store: JobStore) -> None:
    first, created = store.create(JobSpec("a", "b", 5.0, 1, "MES-1"))
    again, created_again = store.create(JobSpec("c", "d", 9.0, 7, "MES-1"))
    assert created and not created_again
    assert again.id == first.id and again.spec == first.spec  # the first request's job stands
    other, _ = store.create(JobSpec("a", "b"))
    anonymous, _ = store.create(JobSpec("a", "b"))
    assert len({first.id, other.id, anonymous.id}) == 3  # no external_id: always a new job
    assert store.find()[1] == 3


def test_the_queue_gives_higher_priority_first_then_oldest(store: JobStore) -> None:
    ids = [store.create(JobSpec("a", "b", priority=p))[0].id for p in (0, 5, 0, 5, -1)]
    order = [store.claim("r").id for _ in ids]  # type: ignore[union-attr]
    assert order == [ids[1], ids[3], ids[0], ids[2], ids[4]]
    assert store.claim("r") is None


def test_two_consoles_claiming_at_once_never_share_a_job(database_url: str, tmp_path: Path) -> None:
    stores = [open_store(database_url, tmp_path) for _ in range(4)]
    for _ in range(200):
        stores[0].create(JobSpec("a", "b"))
    claimed: dict[str, list[int]] = {f"r{i}": [] for i in range(4)}
    start = threading.Barrier(4)

    def claim_all(store: JobStore, robot: str) -> None:
        start.wait()
        while (job := store.claim(robot)) is not None:
            claimed[robot].append(job.id)

    threads = [
        threading.Thread(target=claim_all, args=(s, r))
        for s, r in zip(stores, claimed, strict=True)
    ]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    every = [i for ids in claimed.values() for i in ids]
    assert sorted(every) == sorted(set(every)) and len(every) == 200
    for robot, ids in claimed.items():
        for job_id in ids:
            job = stores[0].get(job_id)
            assert job.robot == robot and [h.state for h in job.history] == ["queued", "assigned"]
    for s in stores:
        s.close()


def test_transitions_follow_the_state_machine_and_the_expected_state(store: JobStore) -> None:
    job, _ = store.create(JobSpec("a", "b", 3.0))
    with pytest.raises(JobConflict, match="queued; it can go to assigned, cancelled, not loading"):
        store.transition(job.id, "loading")
    claimed = store.claim("r1")
    assert claimed is not None
    job = store.transition(claimed.id, "to_pickup", "driving", robot="r1", expect="assigned")
    with pytest.raises(JobConflict, match="is to_pickup now, not assigned"):
        store.transition(job.id, "to_pickup", robot="r2", expect="assigned")
    job = store.transition(job.id, "to_pickup", "retry", robot="r1", attempts=1)
    assert job.attempts == 1 and [h.detail for h in job.history][-2:] == ["driving", "retry"]
    job = store.transition(job.id, "failed", "gave up", reason="no path")
    assert job.reason == "no path" and job.final
    with pytest.raises(JobConflict, match="already failed"):
        store.transition(job.id, "to_dropoff")
    with pytest.raises(JobNotFound):
        store.get(987654)


def test_cancel_and_confirm_rules(store: JobStore) -> None:
    job, _ = store.create(JobSpec("a", "b"))
    with pytest.raises(JobConflict, match="only a job that is loading or unloading"):
        store.confirm(job.id)
    store.claim("r1")
    store.transition(job.id, "to_pickup")
    store.transition(job.id, "loading")
    with pytest.raises(JobConflict, match="asked to confirm unloading"):
        store.confirm(job.id, "unloading")
    assert store.confirm(job.id, "loading", "confirmed by mes").confirmed == "loading"
    # the next state clears the confirmation, so it cannot end the next dwell too
    assert store.transition(job.id, "to_dropoff").confirmed is None
    cancelled = store.cancel(job.id, "cancelled by mes")
    assert cancelled.state == "cancelled" and cancelled.reason == "cancelled by mes"
    assert store.cancel(job.id).history == cancelled.history  # a second cancel changes nothing
    done, _ = store.create(JobSpec("a", "b"))
    store.claim("r1")
    steps: tuple[JobState, ...] = ("to_pickup", "loading", "to_dropoff", "unloading", "done")
    for state in steps:
        store.transition(done.id, state)
    with pytest.raises(JobConflict, match="already done"):
        store.cancel(done.id)


def test_filters_and_pages(store: JobStore) -> None:
    for i in range(12):
        store.create(JobSpec("a" if i % 2 else "c", "b", external_id=f"x{i}"))
    store.claim("r1")
    page, total = store.find(JobFilter(pickup="a"), limit=4, offset=0)
    assert total == 6 and len(page) == 4 and [j.spec.external_id for j in page] == [
        "x11", "x9", "x7", "x5"
    ]  # fmt: skip
    rest, _ = store.find(JobFilter(pickup="a"), limit=4, offset=4)
    assert [j.spec.external_id for j in rest] == ["x3", "x1"]
    assert store.find(JobFilter(states=("assigned",)))[0][0].spec.external_id == "x0"
    assert store.find(JobFilter(states=("queued", "assigned")))[1] == 12
    assert store.find(JobFilter(robot="r1"))[1] == 1
    assert store.find(JobFilter(external_id="x3"))[0][0].spec.pickup == "a"
    oldest, _ = store.find(limit=2, order="oldest")
    assert [j.spec.external_id for j in oldest] == ["x0", "x1"]
    assert store.in_progress("r1")[0].spec.external_id == "x0" and store.in_progress("r2") == []


def test_reopening_keeps_jobs_and_does_not_migrate_twice(database_url: str, tmp_path: Path) -> None:
    first = open_store(database_url, tmp_path)
    job, _ = first.create(JobSpec("a", "b", 2.5, 3, "keep", 1.7e9))
    first.close()
    again = open_store(database_url, tmp_path)
    assert again.get(job.id) == job
    with again._tx(write=False) as cur:
        cur.execute("SELECT version FROM schema_migrations")
        assert [int(r[0]) for r in cur.fetchall()] == list(range(1, latest_version() + 1))
    again.close()


def test_a_database_newer_than_the_code_is_refused(database_url: str, tmp_path: Path) -> None:
    store = open_store(database_url, tmp_path)
    with store._tx() as cur:
        cur.execute(store._sql("INSERT INTO schema_migrations VALUES (?, ?, ?)"),
                    (latest_version() + 1, "from the future", 0.0))  # fmt: skip
    store.close()
    with pytest.raises(JobStoreUnavailable, match="newer than this carga knows"):
        open_store(database_url, tmp_path)


def test_a_bad_database_url_says_what_is_accepted(tmp_path: Path) -> None:
    with pytest.raises(JobStoreUnavailable, match="neither postgresql://"):
        open_store("mysql://x", tmp_path)
    with pytest.raises(JobStoreUnavailable, match="cannot reach the jobs database") as err:
        open_store("postgresql://carga:secret@127.0.0.1:1/none?connect_timeout=1", tmp_path)
    assert "secret" not in str(err.value)  # the password stays out of messages and logs
