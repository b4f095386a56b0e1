"""The SQLite job store: one file, write-ahead log, a commit on disk before a request returns.

``journal_mode=WAL`` lets readers go on while a writer commits, and ``synchronous=FULL`` syncs
the log at every commit, so a job the API accepted survives ``kill -9`` of the console (and a
power cut). Several processes may open the same file: writers take turns (``BEGIN
IMMEDIATE``) and wait up to ``busy_timeout_ms`` for each other.
"""

from __future__ import annotations

import sqlite3
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from server.jobs.errors import JobStoreUnavailable
from server.jobs.migrations import CREATE_VERSIONS, pending
from server.jobs.rows import Cursor
from server.jobs.store import JobStore


class SqliteJobStore(JobStore):
    """Jobs in a SQLite file (created with its schema on first open).

    Args:
        path: the database file; its directory is created if missing.
        busy_timeout_ms: how long a writer waits for another process's transaction.
    """

    dialect = "sqlite"

    def __init__(self, path: Path, busy_timeout_ms: int = 10_000) -> None:
        super().__init__()
        self.path = Path(path)
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            # autocommit mode: transactions are opened explicitly in _transaction
            self._conn = sqlite3.connect(self.path, isolation_level=None,
                                         check_same_thread=False)  # fmt: skip
            self._conn.execute(f"PRAGMA busy_timeout = {int(busy_timeout_ms)}")
            self._conn.execute("PRAGMA journal_mode = WAL")
            self._conn.execute("PRAGMA synchronous = FULL")
            self._conn.execute("PRAGMA foreign_keys = ON")
            self._migrate()
        except sqlite3.Error as err:
            raise JobStoreUnavailable(f"cannot open the jobs database {self.path}: {err}") from err

    def _migrate(self) -> None:
        with self._tx() as cur:
            cur.execute(CREATE_VERSIONS)
            cur.execute("SELECT COALESCE(MAX(version), 0) FROM schema_migrations")
            for migration in pending(int(cur.fetchone()[0])):
                for statement in migration.sqlite:
                    cur.execute(statement)
                cur.execute(
                    "INSERT INTO schema_migrations (version, name, applied_s) VALUES (?, ?, ?)",
                    (migration.version, migration.name, time.time()),
                )

    @contextmanager
    def _transaction(self, write: bool) -> Iterator[Cursor]:
        cur = self._conn.cursor()
        try:
            cur.execute("BEGIN IMMEDIATE" if write else "BEGIN")
            yield cur
            cur.execute("COMMIT")
        except BaseException as err:
            if self._conn.in_transaction:
                self._conn.execute("ROLLBACK")
            if isinstance(err, sqlite3.Error):
                raise JobStoreUnavailable(f"jobs database {self.path}: {err}") from err
            raise
        finally:
            cur.close()

    def close(self) -> None:
        with self._lock:
            self._conn.close()
