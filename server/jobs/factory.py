"""The job store a ``CARGA_DATABASE_URL`` names.

Kept apart from ``store`` so that the interface imports no back-end and each back-end imports
only the interface: ``factory → sqlite, postgres → store``, with no arrow back.
"""

from __future__ import annotations

from pathlib import Path

from server.jobs.errors import JobStoreUnavailable
from server.jobs.postgres import STATEMENT_TIMEOUT_S, PostgresJobStore
from server.jobs.sqlite import SqliteJobStore
from server.jobs.store import JobStore


def open_store(
    database_url: str, data_dir: Path, statement_timeout_s: float = STATEMENT_TIMEOUT_S
) -> JobStore:
    """The store a ``CARGA_DATABASE_URL`` names: ``postgresql://…`` (a queue shared by several
    consoles, its statements cancelled after ``statement_timeout_s``), ``sqlite:///path`` or
    empty (``<data_dir>/jobs.sqlite3``)."""
    url = database_url.strip()
    if url.startswith(("postgresql://", "postgres://")):
        return PostgresJobStore(url, statement_timeout_s=statement_timeout_s)
    if not url:
        return SqliteJobStore(data_dir / "jobs.sqlite3")
    if url.startswith("sqlite:///"):
        path = Path(url.removeprefix("sqlite:///"))
        return SqliteJobStore(path if path.is_absolute() else Path.cwd() / path)
    raise JobStoreUnavailable(
        f"CARGA_DATABASE_URL {url!r} is neither postgresql://user@host/db nor "
        "sqlite:///path/to/file; leave it empty for a SQLite file in the data directory"
    )
