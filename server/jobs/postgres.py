"""The PostgreSQL job store: one queue shared by several consoles (one per robot).

A claim locks the queue's head row with ``SELECT … FOR UPDATE SKIP LOCKED``: consoles claiming
at once each get a different job and none waits for another. Changes to a job lock its row
first (``FOR UPDATE``), so a cancel and a robot's next step cannot both apply. Migrations run
under a transaction-level advisory lock, so consoles starting together migrate once.

No call waits forever: TCP keepalives notice a peer that vanished without closing (a cable
pulled, a NAT that forgot the connection), ``tcp_user_timeout`` bounds unacknowledged writes,
``statement_timeout`` cancels a statement that runs or waits for a lock too long, and
``idle_in_transaction_session_timeout`` makes the server drop a console that died inside a
transaction with rows locked. A broken connection is replaced at the next call.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager

import psycopg
from psycopg.conninfo import conninfo_to_dict, make_conninfo

from server.jobs.errors import JobStoreUnavailable
from server.jobs.migrations import CREATE_VERSIONS, pending
from server.jobs.rows import Cursor
from server.jobs.store import JobStore

#: key of the advisory lock held while migrating (any constant shared by every console)
_MIGRATION_LOCK = 0x6361726761  # "carga"

# libpq connection parameters ``keepalives``, ``keepalives_idle``, ``keepalives_interval``,
# ``keepalives_count`` and ``tcp_user_timeout`` (PostgreSQL documentation, libpq "Parameter Key
# Words"); a dead peer is noticed after about idle + interval x count = 25 s.
KEEPALIVES_IDLE_S = 10
KEEPALIVES_INTERVAL_S = 5
KEEPALIVES_COUNT = 3
TCP_USER_TIMEOUT_S = 30
#: longest a statement may run (or wait for a row lock) before the server cancels it
STATEMENT_TIMEOUT_S = 10.0


class PostgresJobStore(JobStore):
    """Jobs in a PostgreSQL database (its schema created or upgraded on open).

    Args:
        url: ``postgresql://user:password@host:port/database`` (libpq syntax); parameters it
            names (``keepalives_idle``, ``options=-c statement_timeout=…``) win over the
            defaults here.
        connect_timeout_s: how long to wait for the server.
        statement_timeout_s: longest a statement may run or wait for a lock; a transaction
            left idle by a dead console is ended by the server after twice as long.
    """

    dialect = "postgresql"
    _claim_lock = " FOR UPDATE SKIP LOCKED"
    _row_lock = " FOR UPDATE"

    def __init__(
        self, url: str, connect_timeout_s: float = 10.0,
        statement_timeout_s: float = STATEMENT_TIMEOUT_S,
    ) -> None:  # fmt: skip
        super().__init__()
        if not statement_timeout_s > 0:
            raise ValueError(f"statement_timeout_s must be > 0 seconds, not {statement_timeout_s}")
        self.url = url
        self._timeout_s = connect_timeout_s
        self.statement_timeout_s = statement_timeout_s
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
                self._conn = psycopg.connect(self._conninfo(), autocommit=True)
            except psycopg.Error as err:
                raise JobStoreUnavailable(
                    f"cannot reach the jobs database {_redact(self.url)}: {err}".strip()
                ) from err
        return self._conn

    def _conninfo(self) -> str:
        """The connection parameters: keepalives and timeouts, then what the URL says."""
        statement_ms = max(1, round(1000 * self.statement_timeout_s))
        given: dict[str, str | int] = {k: v for k, v in conninfo_to_dict(self.url).items()
                                       if v is not None}  # fmt: skip
        options = (
            f"-c statement_timeout={statement_ms} "
            f"-c idle_in_transaction_session_timeout={2 * statement_ms} "
            f"{given.pop('options', '')}"  # later -c settings win: the URL's own
        )
        params: dict[str, str | int] = {
            "connect_timeout": max(1, round(self._timeout_s)),
            "keepalives": 1,
            "keepalives_idle": KEEPALIVES_IDLE_S,
            "keepalives_interval": KEEPALIVES_INTERVAL_S,
            "keepalives_count": KEEPALIVES_COUNT,
            "tcp_user_timeout": 1000 * TCP_USER_TIMEOUT_S,
            **given,
            "options": options.strip(),
        }
        return make_conninfo("", **params)

    @contextmanager
    def _transaction(self, write: bool) -> Iterator[Cursor]:
        conn = self._connection()
        try:
            with conn.transaction(), conn.cursor() as cur:
                yield cur
        except psycopg.errors.QueryCanceled as err:
            raise JobStoreUnavailable(
                f"jobs database {_redact(self.url)}: a statement took longer than the "
                f"{self.statement_timeout_s:g} s statement timeout and was cancelled ({err}); "
                "the server is overloaded or a lock is held too long"
            ) from err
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
