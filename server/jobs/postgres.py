"""The PostgreSQL job store: one queue shared by several consoles (one per robot).

A claim locks the queue's head row with ``SELECT … FOR UPDATE SKIP LOCKED``: consoles claiming
at once each get a different job and none waits for another. Changes to a job lock its row
first (``FOR UPDATE``), so a cancel and a robot's next step cannot both apply. Migrations run
under a transaction-level advisory lock, so consoles starting together migrate once.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager

import psycopg

from server.jobs.errors import JobStoreUnavailable
from server.jobs.migrations import CREATE_VERSIONS, pending
from server.jobs.store import Cursor, JobStore

#: key of the advisory lock held while migrating (any constant shared by every console)
_MIGRATION_LOCK = 0x6361726761  # "carga"


class PostgresJobStore(JobStore):
    """Jobs in a PostgreSQL database (its schema created or upgraded on open).

    Args:
        url: ``postgresql://user:password@host:port/database`` (libpq syntax).
        connect_timeout_s: how long to wait for the server.
    """

    dialect = "postgresql"
    _claim_lock = " FOR UPDATE SKIP LOCKED"
    _row_lock = " FOR UPDATE"

    def __init__(self, url: str, connect_timeout_s: float = 10.0) -> None:
        super().__init__()
        self.url = url
        self._timeout_s = connect_timeout_s
        self._conn: psycopg.Connection | None = None
        with self._tx() as cur:
            cur.execute("SELECT pg_advisory_xact_lock(%s)", (_MIGRATION_LOCK,))
            cur.execute(CREATE_VERSIONS)
            cur.execute("SELECT COALESCE(MAX(version), 0) FROM schema_migrations")
            for migration in pending(int(cur.fetchone()[0])):
                for statement in migration.postgresql:
                    cur.execute(statement)
                cur.execute(
                    "INSERT INTO schema_migrations (version, name, applied_s) VALUES (%s, %s, %s)",
                    (migration.version, migration.name, time.time()),
                )

    def _sql(self, sql: str) -> str:
        return sql.replace("?", "%s")

    def _connection(self) -> psycopg.Connection:
        if self._conn is None or self._conn.closed or self._conn.broken:
            try:
                self._conn = psycopg.connect(
                    self.url, autocommit=True, connect_timeout=max(1, round(self._timeout_s))
                )
            except psycopg.Error as err:
                raise JobStoreUnavailable(
                    f"cannot reach the jobs database {_redact(self.url)}: {err}".strip()
                ) from err
        return self._conn

    @contextmanager
    def _transaction(self, write: bool) -> Iterator[Cursor]:
        conn = self._connection()
        try:
            with conn.transaction(), conn.cursor() as cur:
                yield cur
        except psycopg.Error as err:
            raise JobStoreUnavailable(f"jobs database {_redact(self.url)}: {err}") from err

    def close(self) -> None:
        with self._lock:
            if self._conn is not None:
                self._conn.close()
                self._conn = None


def _redact(url: str) -> str:
    """The URL without its password (for messages and logs)."""
    scheme, sep, rest = url.partition("://")
    creds, at, host = rest.rpartition("@")
    if not at or ":" not in creds:
        return url
    return f"{scheme}{sep}{creds.split(':', 1)[0]}:***@{host}"
