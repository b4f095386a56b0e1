"""The job store: one interface, with SQL shared by the SQLite and PostgreSQL back-ends.

Every change is one transaction that reads the job's state, checks the edge against the state
machine and writes the new state with a history row, so two consoles racing on a job cannot
both win: SQLite serialises writers (``BEGIN IMMEDIATE``), PostgreSQL locks the row
(``SELECT … FOR UPDATE``), and a claim skips rows another console holds (``SKIP LOCKED``).

A dispatcher holds the jobs it works on by a :class:`Lease`: a claim or a take-over writes its
token and an expiry, a heartbeat (:meth:`JobStore.renew`) pushes the expiry on, and every change
a dispatcher makes names its lease and is refused (:class:`LeaseLost`) once another took the job.
Expiry times are compared with the clock of whichever console asks, so the consoles of a fleet
need clocks that agree (NTP) to well within a lease.

Methods are synchronous (callers in asyncio run them in a worker thread); a store is safe to
share between threads.
"""

from __future__ import annotations

import threading
import time
from abc import ABC, abstractmethod
from collections.abc import Iterator, Sequence
from contextlib import AbstractContextManager, contextmanager
from dataclasses import dataclass
from typing import Any, Literal, cast

from server.jobs.errors import JobConflict, JobNotFound, LeaseHeld, LeaseLost
from server.jobs.models import (
    IN_PROGRESS,
    RESUME_STATE,
    HistoryEntry,
    Job,
    JobSpec,
    JobState,
    Lease,
    check_transition,
)
from server.jobs.rows import COLUMNS, IN_PROGRESS_SQL, Cursor, Locked, job_from_row


@dataclass(frozen=True)
class JobFilter:
    """Which jobs ``find`` returns (every field optional; all given must match)."""

    states: tuple[JobState, ...] = ()
    robot: str | None = None
    pickup: str | None = None
    dropoff: str | None = None
    external_id: str | None = None


class JobStore(ABC):
    """Jobs and their histories, persistent and shared by every console that opens the same
    database. ``now_s`` arguments are Unix seconds (default: the clock)."""

    #: ``sqlite`` or ``postgresql``
    dialect: str = ""

    def __init__(self) -> None:
        self._lock = threading.Lock()

    # -- what a back-end provides ------------------------------------------------------

    @abstractmethod
    def _transaction(self, write: bool) -> AbstractContextManager[Cursor]:
        """A context manager yielding a cursor inside one transaction (commit on success)."""

    @abstractmethod
    def close(self) -> None:
        """Close the connection."""

    def _sql(self, sql: str) -> str:
        """``sql`` in the back-end's placeholder style (written with ``?``)."""
        return sql

    #: appended to the claim's SELECT (PostgreSQL: skip rows another console holds)
    _claim_lock = ""
    #: appended to a job's SELECT before a change (PostgreSQL: lock the row)
    _row_lock = ""

    @contextmanager
    def _tx(self, write: bool = True) -> Iterator[Cursor]:
        with self._lock, self._transaction(write) as cur:
            yield cur

    # -- the interface ----------------------------------------------------------------

    def create(self, spec: JobSpec, now_s: float | None = None) -> tuple[Job, bool]:
        """Queue a job; with an ``external_id`` already seen, the existing job and ``False``."""
        now = time.time() if now_s is None else now_s
        with self._tx() as cur:
            if spec.external_id is not None:
                row = self._one(cur, "SELECT id FROM jobs WHERE external_id = ?",
                                (spec.external_id,))  # fmt: skip
                if row is not None:
                    return self._load(cur, int(row[0])), False
            cur.execute(
                self._sql(
                    "INSERT INTO jobs (external_id, pickup, dropoff, payload_kg, priority, "
                    "deadline_s, state, robot, reason, attempts, confirmed, created_s, updated_s) "
                    "VALUES (?, ?, ?, ?, ?, ?, 'queued', NULL, '', 0, NULL, ?, ?) "
                    # another console may insert the same external_id at the same moment
                    "ON CONFLICT (external_id) DO NOTHING RETURNING id"
                ),
                (
                    spec.external_id,
                    spec.pickup,
                    spec.dropoff,
                    spec.payload_kg,
                    spec.priority,
                    spec.deadline_s,
                    now,
                    now,
                ),  # fmt: skip
            )
            inserted = cur.fetchone()
            if inserted is None:
                row = self._one(cur, "SELECT id FROM jobs WHERE external_id = ?",
                                (spec.external_id,))  # fmt: skip
                return self._load(cur, int(row[0])), False
            job_id = int(inserted[0])
            self._history(cur, job_id, "queued", now, "accepted", None)
            return self._load(cur, job_id), True

    def get(self, job_id: int) -> Job:
        """The job with this id; :class:`JobNotFound` if there is none."""
        with self._tx(write=False) as cur:
            return self._load(cur, job_id)

    def find(
        self,
        where: JobFilter | None = None,
        limit: int = 50,
        offset: int = 0,
        order: Literal["newest", "oldest"] = "newest",
    ) -> tuple[list[Job], int]:
        """Jobs matching ``where`` (newest or oldest first) and how many match in all."""
        where = where or JobFilter()
        clauses: list[str] = []
        params: list[Any] = []
        if where.states:
            clauses.append(f"state IN ({', '.join('?' for _ in where.states)})")
            params.extend(where.states)
        for column in ("robot", "pickup", "dropoff", "external_id"):
            value = getattr(where, column)
            if value is not None:
                clauses.append(f"{column} = ?")
                params.append(value)
        cond = f" WHERE {' AND '.join(clauses)}" if clauses else ""
        direction = "DESC" if order == "newest" else "ASC"
        with self._tx(write=False) as cur:
            total = int(self._one(cur, f"SELECT COUNT(*) FROM jobs{cond}", params)[0])
            cur.execute(
                self._sql(
                    f"SELECT {COLUMNS} FROM jobs{cond} ORDER BY id {direction} LIMIT ? OFFSET ?"
                ),
                (*params, limit, offset),
            )
            rows = cur.fetchall()
            return self._with_history(cur, rows), total

    def claim(
        self, robot: str, now_s: float | None = None, lease: Lease | None = None
    ) -> Job | None:
        """Take the highest-priority, oldest queued job for ``robot`` (``None``: queue empty),
        held by ``lease`` if given. Two consoles claiming at once never get the same job."""
        now = time.time() if now_s is None else now_s
        with self._tx() as cur:
            row = self._one(
                cur,
                "SELECT id FROM jobs WHERE state = 'queued' ORDER BY priority DESC, id ASC "
                "LIMIT 1" + self._claim_lock,
                (),
            )
            if row is None:
                return None
            job_id = int(row[0])
            cur.execute(
                self._sql(
                    "UPDATE jobs SET state = 'assigned', robot = ?, attempts = 0, "
                    "confirmed = NULL, updated_s = ? WHERE id = ? AND state = 'queued'"
                ),
                (robot, now, job_id),
            )
            if lease is not None:
                self._hold(cur, job_id, lease, now)
            self._history(cur, job_id, "assigned", now, f"claimed by {robot}", robot)
            return self._load(cur, job_id)

    def transition(
        self,
        job_id: int,
        to: JobState,
        detail: str = "",
        *,
        robot: str | None = None,
        expect: JobState | None = None,
        reason: str | None = None,
        attempts: int | None = None,
        lease: Lease | None = None,
        now_s: float | None = None,
    ) -> Job:
        """Move a job to ``to`` (or record a repeat of its state) with a history entry.

        Args:
            expect: the state the caller believes the job is in; :class:`JobConflict` if it
                has changed meanwhile (another console or a cancel got there first).
            reason: set the job's reason (failure or cancellation).
            attempts: set the failed tries of the current leg.
            lease: the caller's lease; :class:`LeaseLost` unless it still holds the job (the
                change also renews it).
        """
        now = time.time() if now_s is None else now_s
        with self._tx() as cur:
            row = self._locked(cur, job_id)
            state = row.state
            if lease is not None and row.token != lease.token:
                raise LeaseLost(
                    f"job {job_id} is no longer this console's: {row.robot or 'nobody'} holds "
                    f"it now (lease generation {row.generation}); this console's change to {to} "
                    "was refused"
                )
            if expect is not None and state != expect:
                raise JobConflict(f"job {job_id} is {state} now, not {expect}")
            check_transition(job_id, state, to)
            if lease is not None:
                self._renew_one(cur, job_id, lease, now)
            self._set_state(cur, job_id, to, now, reason, attempts)
            self._history(cur, job_id, to, now, detail, robot)
            return self._load(cur, job_id)

    def cancel(self, job_id: int, detail: str = "cancelled", now_s: float | None = None) -> Job:
        """Cancel a job that has not ended; cancelling a cancelled job changes nothing.
        :class:`JobConflict` for a job that is done or failed."""
        now = time.time() if now_s is None else now_s
        with self._tx() as cur:
            state = self._state_for_update(cur, job_id)
            if state == "cancelled":
                return self._load(cur, job_id)
            check_transition(job_id, state, "cancelled")
            self._set_state(cur, job_id, "cancelled", now, detail, None)
            self._history(cur, job_id, "cancelled", now, detail, None)
            return self._load(cur, job_id)

    def confirm(
        self, job_id: int, state: JobState | None = None, detail: str = "confirmed",
        now_s: float | None = None,
    ) -> Job:  # fmt: skip
        """Confirm the loading or unloading the job waits for (``state`` guards against a late
        confirmation landing on the next dwell); :class:`JobConflict` when it waits for none."""
        now = time.time() if now_s is None else now_s
        with self._tx() as cur:
            current = self._state_for_update(cur, job_id)
            wanted = state or current
            if current not in ("loading", "unloading") or current != wanted:
                raise JobConflict(
                    f"job {job_id} is {current}; only a job that is loading or unloading can be "
                    f"confirmed" + (f" (asked to confirm {state})" if state else "")
                )
            cur.execute(
                self._sql("UPDATE jobs SET confirmed = ?, updated_s = ? WHERE id = ?"),
                (current, now, job_id),
            )
            self._history(cur, job_id, current, now, detail, None)
            return self._load(cur, job_id)

    def in_progress(self, robot: str) -> list[Job]:
        """The jobs ``robot`` was working on (oldest first)."""
        jobs, _ = self.find(
            JobFilter(states=tuple(sorted(IN_PROGRESS)), robot=robot), limit=1000, order="oldest"
        )
        return jobs

    # -- leases -------------------------------------------------------------------------

    def resumable(
        self, robot: str, lease: Lease, now_s: float | None = None
    ) -> tuple[list[Job], list[Job]]:
        """Jobs in progress this dispatcher may take (:meth:`take_over`): its own, ``robot``'s
        released ones and any whose lease expired, ``robot``'s first, then oldest first; and
        ``robot``'s jobs that another live lease holds (a console with the same id running, or
        this console's previous process whose lease has not expired yet)."""
        now = time.time() if now_s is None else now_s
        with self._tx(write=False) as cur:
            cur.execute(
                self._sql(
                    f"SELECT {COLUMNS} FROM jobs WHERE {IN_PROGRESS_SQL} "
                    "AND (robot = ? OR lease_expires_s <= ?) "
                    "ORDER BY CASE WHEN robot = ? THEN 0 ELSE 1 END, id LIMIT 1000"
                ),
                (robot, now, robot),
            )
            jobs = self._with_history(cur, cur.fetchall())
        takeable: list[Job] = []
        held: list[Job] = []
        for job in jobs:
            free = job.lease_token is None and job.robot == robot
            ok = job.held_by(lease) or free or job.lease_expires_s <= now
            (takeable if ok else held).append(job)
        return takeable, held

    def take_over(
        self, job_id: int, robot: str, lease: Lease, why: str, now_s: float | None = None
    ) -> Job:
        """Hold a job in progress by ``lease`` for ``robot`` and move it to where it resumes
        (``RESUME_STATE``); :class:`LeaseHeld` if another live lease holds it, and
        :class:`JobConflict` if it is no longer in progress. ``why`` says why ``robot``
        resumes its own job (e.g. "after a restart")."""
        now = time.time() if now_s is None else now_s
        with self._tx() as cur:
            row = self._locked(cur, job_id)
            if row.state not in IN_PROGRESS:
                raise JobConflict(f"job {job_id} is {row.state}; only a job in progress resumes")
            free = row.token is None and row.robot == robot
            if row.token != lease.token and not free and row.expires_s > now:
                raise LeaseHeld(
                    f"job {job_id} is held by a running console named {row.robot!r} for "
                    f"another {row.expires_s - now:.1f} s; it is taken over only when that "
                    "lease expires"
                )
            if row.robot == robot:
                detail = f"resumed on {robot} {why} (was {row.state})"
            else:
                detail = (f"taken over by {robot} from {row.robot}, whose lease expired "
                          f"(was {row.state})")  # fmt: skip
            to = RESUME_STATE[row.state]
            cur.execute(self._sql("UPDATE jobs SET robot = ? WHERE id = ?"), (robot, job_id))
            self._hold(cur, job_id, lease, now)
            self._set_state(cur, job_id, to, now, None, None)
            self._history(cur, job_id, to, now, detail, robot)
            return self._load(cur, job_id)

    def renew(self, lease: Lease, now_s: float | None = None) -> list[int]:
        """Extend every lease ``lease`` still holds (the heartbeat); the ids of those jobs."""
        now = time.time() if now_s is None else now_s
        with self._tx() as cur:
            cur.execute(
                self._sql(
                    f"UPDATE jobs SET lease_expires_s = ? WHERE lease_token = ? "
                    f"AND {IN_PROGRESS_SQL} RETURNING id"
                ),
                (now + lease.duration_s, lease.token),
            )
            return sorted(int(r[0]) for r in cur.fetchall())

    def release(self, lease: Lease) -> None:
        """Let go of ``lease``'s jobs at a clean stop: the same console id resumes them at once
        after a restart, other consoles only when the lease expires."""
        with self._tx() as cur:
            cur.execute(
                self._sql(
                    "UPDATE jobs SET lease_token = NULL "
                    f"WHERE lease_token = ? AND {IN_PROGRESS_SQL}"
                ),
                (lease.token,),
            )

    # -- helpers ----------------------------------------------------------------------

    def _one(self, cur: Cursor, sql: str, params: Sequence[Any]) -> Any:
        cur.execute(self._sql(sql), params)
        return cur.fetchone()

    def _state_for_update(self, cur: Cursor, job_id: int) -> JobState:
        return self._locked(cur, job_id).state

    def _locked(self, cur: Cursor, job_id: int) -> Locked:
        """The job's row locked for a change."""
        row = self._one(
            cur,
            "SELECT state, robot, lease_token, lease_expires_s, lease_generation FROM jobs "
            "WHERE id = ?" + self._row_lock,
            (job_id,),
        )
        if row is None:
            raise JobNotFound(f"no job has id {job_id}")
        return Locked(cast(JobState, row[0]), row[1], row[2], float(row[3]), int(row[4]))

    def _hold(self, cur: Cursor, job_id: int, lease: Lease, now: float) -> None:
        """Give the job to ``lease`` (a new generation)."""
        cur.execute(
            self._sql(
                "UPDATE jobs SET lease_token = ?, lease_expires_s = ?, "
                "lease_generation = lease_generation + 1 WHERE id = ?"
            ),
            (lease.token, now + lease.duration_s, job_id),
        )

    def _renew_one(self, cur: Cursor, job_id: int, lease: Lease, now: float) -> None:
        cur.execute(self._sql("UPDATE jobs SET lease_expires_s = ? WHERE id = ?"),
                    (now + lease.duration_s, job_id))  # fmt: skip

    def _set_state(
        self, cur: Cursor, job_id: int, to: JobState, now: float, reason: str | None,
        attempts: int | None,
    ) -> None:  # fmt: skip
        sets = ["state = ?", "updated_s = ?", "confirmed = NULL"]
        params: list[Any] = [to, now]
        if reason is not None:
            sets.append("reason = ?")
            params.append(reason)
        if attempts is not None:
            sets.append("attempts = ?")
            params.append(attempts)
        cur.execute(self._sql(f"UPDATE jobs SET {', '.join(sets)} WHERE id = ?"),
                    (*params, job_id))  # fmt: skip

    def _history(
        self, cur: Cursor, job_id: int, state: JobState, now: float, detail: str,
        robot: str | None,
    ) -> None:  # fmt: skip
        cur.execute(
            self._sql(
                "INSERT INTO job_history (job_id, state, at_s, detail, robot) "
                "VALUES (?, ?, ?, ?, ?)"
            ),
            (job_id, state, now, detail, robot),
        )

    def _load(self, cur: Cursor, job_id: int) -> Job:
        row = self._one(cur, f"SELECT {COLUMNS} FROM jobs WHERE id = ?", (job_id,))
        if row is None:
            raise JobNotFound(f"no job has id {job_id}")
        return self._with_history(cur, [row])[0]

    def _with_history(self, cur: Cursor, rows: list[Any]) -> list[Job]:
        if not rows:
            return []
        ids = [int(r[0]) for r in rows]
        cur.execute(
            self._sql(
                "SELECT job_id, state, at_s, detail, robot FROM job_history "
                f"WHERE job_id IN ({', '.join('?' for _ in ids)}) ORDER BY id"
            ),
            ids,
        )
        history: dict[int, list[HistoryEntry]] = {i: [] for i in ids}
        for job_id, state, at_s, detail, robot in cur.fetchall():
            history[int(job_id)].append(HistoryEntry(state, float(at_s), detail or "", robot))
        return [job_from_row(r, tuple(history[int(r[0])])) for r in rows]
