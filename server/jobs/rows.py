"""How a job is kept as a row of the ``jobs`` table and read back (shared by the store and its
back-ends)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, NamedTuple, Protocol

from server.jobs.models import IN_PROGRESS, HistoryEntry, Job, JobSpec, JobState

#: the columns ``job_from_row`` reads, in its order
COLUMNS = (
    "id, external_id, pickup, dropoff, payload_kg, priority, deadline_s, state, robot, reason, "
    "attempts, confirmed, created_s, updated_s, lease_token, lease_expires_s, lease_generation"
)
#: the SQL condition "the job is in progress"
IN_PROGRESS_SQL = f"state IN ({', '.join(repr(s) for s in sorted(IN_PROGRESS))})"


class Cursor(Protocol):
    """The part of a DB-API cursor the store uses (sqlite3 and psycopg both fit)."""

    def execute(self, sql: str, params: Sequence[Any] = ...) -> Any: ...

    def fetchone(self) -> Any: ...

    def fetchall(self) -> list[Any]: ...


class Locked(NamedTuple):
    """A job's row as read, locked, before a change."""

    state: JobState
    robot: str | None
    token: str | None
    expires_s: float
    generation: int


def job_from_row(row: Sequence[Any], history: tuple[HistoryEntry, ...]) -> Job:
    """The job a row of ``COLUMNS`` holds, with its history."""
    (job_id, external_id, pickup, dropoff, payload_kg, priority, deadline_s, state, robot,
     reason, attempts, confirmed, created_s, updated_s, lease_token, lease_expires_s,
     lease_generation) = row  # fmt: skip
    return Job(
        id=int(job_id),
        spec=JobSpec(
            pickup=pickup,
            dropoff=dropoff,
            payload_kg=float(payload_kg),
            priority=int(priority),
            external_id=external_id,
            deadline_s=None if deadline_s is None else float(deadline_s),
        ),
        state=state,
        robot=robot,
        reason=reason or "",
        attempts=int(attempts),
        confirmed=confirmed,
        created_s=float(created_s),
        updated_s=float(updated_s),
        history=history,
        lease_token=lease_token,
        lease_expires_s=float(lease_expires_s),
        lease_generation=int(lease_generation),
    )
