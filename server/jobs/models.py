"""Transport jobs as values, and the state machine they move through.

A job carries a load from a pick-up station to a drop-off station::

    queued → assigned → to_pickup → loading → to_dropoff → unloading → done
                 (any state that is not final) → failed | cancelled

Two more edges exist for a console that restarts while a job is in progress: ``loading`` goes
back to ``to_pickup`` and ``unloading`` back to ``to_dropoff`` (the robot drives to the station
again and the dwell starts over), and a leg may repeat (``to_pickup → to_pickup``) when it is
retried. Every change is kept in the job's history with its time.

A console works on a job only while it holds the job's lease (see :class:`Lease`): a token of
its own, renewed by a heartbeat. A console that stops renewing loses the job to another
console once the lease has expired, and a console whose lease was taken is refused its next
change (fencing), so two consoles never drive one job.
"""

from __future__ import annotations

import datetime as dt
import uuid
from dataclasses import dataclass, field
from typing import Any, Literal, get_args

from server.jobs.errors import JobConflict

JobState = Literal[
    "queued",
    "assigned",
    "to_pickup",
    "loading",
    "to_dropoff",
    "unloading",
    "done",
    "failed",
    "cancelled",
]
JOB_STATES: tuple[JobState, ...] = get_args(JobState)
FINAL: frozenset[JobState] = frozenset({"done", "failed", "cancelled"})
#: States in which a robot is working on the job.
IN_PROGRESS: frozenset[JobState] = frozenset(
    {"assigned", "to_pickup", "loading", "to_dropoff", "unloading"}
)

TRANSITIONS: dict[JobState, frozenset[JobState]] = {
    "queued": frozenset({"assigned", "cancelled"}),
    "assigned": frozenset({"to_pickup", "failed", "cancelled"}),
    "to_pickup": frozenset({"to_pickup", "loading", "failed", "cancelled"}),
    "loading": frozenset({"to_dropoff", "to_pickup", "failed", "cancelled"}),
    "to_dropoff": frozenset({"to_dropoff", "unloading", "failed", "cancelled"}),
    "unloading": frozenset({"done", "to_dropoff", "failed", "cancelled"}),
    "done": frozenset(),
    "failed": frozenset(),
    "cancelled": frozenset(),
}

#: Where a job in progress continues after its console restarted: a leg is driven again, and a
#: dwell that was under way starts over at its station (the robot may have been moved since).
RESUME_STATE: dict[JobState, JobState] = {
    "assigned": "to_pickup",
    "to_pickup": "to_pickup",
    "loading": "to_pickup",
    "to_dropoff": "to_dropoff",
    "unloading": "to_dropoff",
}


def check_transition(job_id: int, src: JobState, dst: JobState) -> None:
    """Raise :class:`JobConflict` unless ``src → dst`` is an edge of the state machine."""
    if dst not in TRANSITIONS[src]:
        if src in FINAL:
            raise JobConflict(f"job {job_id} is already {src}; a {src} job cannot change")
        allowed = ", ".join(sorted(TRANSITIONS[src]))
        raise JobConflict(f"job {job_id} is {src}; it can go to {allowed}, not {dst}")


@dataclass(frozen=True)
class Lease:
    """The right of one running dispatcher to work on the jobs it holds.

    Args:
        duration_s: how long a claim, a take-over or a renewal holds a job (wall seconds).
        token: this dispatcher's own fencing token; a fresh one per process, so that two
            consoles configured with the same console id still hold different leases.
    """

    duration_s: float
    token: str = field(default_factory=lambda: uuid.uuid4().hex)

    def __post_init__(self) -> None:
        if not self.duration_s > 0:
            raise ValueError(f"a lease must last more than 0 s, not {self.duration_s}")


@dataclass(frozen=True)
class JobSpec:
    """What the MES asks for.

    Args:
        pickup: station where the load is picked up.
        dropoff: station where it is delivered (another station).
        payload_kg: mass of the load in kilograms.
        priority: higher goes first; equal priorities go oldest first.
        external_id: the MES's own id; a second request with the same one is the same job.
        deadline_s: when the MES wants it delivered (Unix seconds), for information.
    """

    pickup: str
    dropoff: str
    payload_kg: float = 0.0
    priority: int = 0
    external_id: str | None = None
    deadline_s: float | None = None


@dataclass(frozen=True)
class HistoryEntry:
    """One step of a job: the state it entered (or stayed in), when, why and on which robot."""

    state: JobState
    at_s: float
    detail: str = ""
    robot: str | None = None


@dataclass(frozen=True)
class Job:
    """A transport job as stored.

    Args:
        id: the store's id (increasing: a larger id was accepted later).
        spec: what was asked.
        state: where the job is now.
        robot: the console (robot) that claimed it, if any.
        reason: why it failed or was cancelled.
        attempts: failed tries of the current leg.
        confirmed: the dwell state (``loading``/``unloading``) an operator or the MES confirmed.
        created_s, updated_s: Unix seconds.
        history: every step, oldest first.
        lease_token: the token of the dispatcher holding the job (``None``: released).
        lease_expires_s: Unix seconds after which another console may take the job over.
        lease_generation: how many times a dispatcher took the job (claim or take-over).
    """

    id: int
    spec: JobSpec
    state: JobState
    robot: str | None
    reason: str
    attempts: int
    confirmed: JobState | None
    created_s: float
    updated_s: float
    history: tuple[HistoryEntry, ...] = ()
    lease_token: str | None = None
    lease_expires_s: float = 0.0
    lease_generation: int = 0

    @property
    def final(self) -> bool:
        """Whether the job has ended (done, failed or cancelled)."""
        return self.state in FINAL

    def held_by(self, lease: Lease) -> bool:
        """Whether ``lease`` is the one holding this job."""
        return self.lease_token == lease.token


def iso(t_s: float | None) -> str | None:
    """Unix seconds as an ISO 8601 UTC time (``None`` stays ``None``)."""
    if t_s is None:
        return None
    return dt.datetime.fromtimestamp(t_s, dt.UTC).isoformat().replace("+00:00", "Z")


def job_to_dict(job: Job) -> dict[str, Any]:
    """The job as JSON-ready data: what ``GET /jobs/{id}``, the telemetry WebSocket and the
    webhooks send (times in ISO 8601 UTC)."""
    s = job.spec
    return {
        "id": job.id,
        "external_id": s.external_id,
        "pickup": s.pickup,
        "dropoff": s.dropoff,
        "payload_kg": s.payload_kg,
        "priority": s.priority,
        "deadline": iso(s.deadline_s),
        "state": job.state,
        "robot": job.robot,
        "reason": job.reason,
        "attempts": job.attempts,
        "lease_expires_at": iso(job.lease_expires_s) if job.state in IN_PROGRESS else None,
        "created_at": iso(job.created_s),
        "updated_at": iso(job.updated_s),
        "history": [
            {"state": h.state, "at": iso(h.at_s), "detail": h.detail, "robot": h.robot}
            for h in job.history
        ],
    }
