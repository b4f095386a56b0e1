"""The PostgreSQL store cannot be blocked forever: keepalives on its connection, and a statement
timeout after which a statement fails with a clear error while the store keeps working."""

from __future__ import annotations

from collections.abc import Iterator

import psycopg
import pytest

from server.jobs.errors import JobStoreUnavailable
from server.jobs.models import JobSpec
from server.jobs.postgres import KEEPALIVES_COUNT, KEEPALIVES_IDLE_S, PostgresJobStore
from tests.server.jobs.postgres_server import fresh_database


@pytest.fixture
def pg_store(postgres_url: str) -> Iterator[PostgresJobStore]:
    store = PostgresJobStore(fresh_database(postgres_url), statement_timeout_s=0.5)
    yield store
    store.close()


def _connection(store: PostgresJobStore) -> psycopg.Connection:
    return store._connection()


def test_a_statement_longer_than_the_timeout_fails_clearly_and_the_store_goes_on(
    pg_store: PostgresJobStore,
) -> None:
    job, _ = pg_store.create(JobSpec("a", "b"))
    with pytest.raises(JobStoreUnavailable, match=r"longer than the 0.5 s statement timeout"):
        with pg_store._tx() as cur:
            cur.execute("SELECT pg_sleep(3)")
    assert pg_store.get(job.id) == job  # same connection, usable after the cancel
    again, created = pg_store.create(JobSpec("c", "d"))
    assert created and again.id == job.id + 1


def test_a_row_lock_held_by_a_stuck_console_does_not_block_a_change_forever(
    pg_store: PostgresJobStore,
) -> None:
    job, _ = pg_store.create(JobSpec("a", "b"))
    # another client takes the job's row lock and never commits (a console frozen mid-change)
    with psycopg.connect(pg_store.url) as stuck:
        stuck.execute("SELECT id FROM jobs WHERE id = %s FOR UPDATE", (job.id,))
        with pytest.raises(JobStoreUnavailable, match="statement timeout"):
            pg_store.cancel(job.id)
    assert pg_store.cancel(job.id).state == "cancelled"  # the lock gone, the change goes through


def test_the_connection_has_keepalives_and_server_side_timeouts(
    pg_store: PostgresJobStore,
) -> None:
    conn = _connection(pg_store)
    params = conn.info.get_parameters()
    assert params["keepalives"] == "1"
    assert params["keepalives_idle"] == str(KEEPALIVES_IDLE_S)
    assert params["keepalives_count"] == str(KEEPALIVES_COUNT)
    with pg_store._tx(write=False) as cur:
        cur.execute("SHOW statement_timeout")
        assert cur.fetchone()[0] == "500ms"
        cur.execute("SHOW idle_in_transaction_session_timeout")
        assert cur.fetchone()[0] == "1s"


def test_the_url_s_own_settings_win(postgres_url: str) -> None:
    url = fresh_database(postgres_url) + "?keepalives_idle=42&options=-c%20statement_timeout%3D7s"
    store = PostgresJobStore(url)
    try:
        assert _connection(store).info.get_parameters()["keepalives_idle"] == "42"
        with store._tx(write=False) as cur:
            cur.execute("SHOW statement_timeout")
            assert cur.fetchone()[0] == "7s"
    finally:
        store.close()
