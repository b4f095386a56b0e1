"""Transport jobs for the MES: create (idempotent on ``external_id``), list, read, cancel and
confirm loading/unloading. Job events also stream on ``WS /telemetry`` (``"type": "job"``)."""

from __future__ import annotations

import datetime as dt
from typing import Annotated, Literal

from fastapi import APIRouter, Depends, HTTPException, Path, Query, Request, Response, status
from pydantic import AwareDatetime, BaseModel, ConfigDict, Field
from pydantic.types import FiniteFloat

from server.api.auth import Principal
from server.api.deps import JobsWriter, Reader, get_principal
from server.api.problems import problems
from server.jobs.models import Job, JobSpec, JobState, job_to_dict
from server.jobs.service import Jobs
from server.jobs.store import JobFilter
from server.vda5050.work_source import refuse_unless_jobs

router = APIRouter(prefix="/jobs", tags=["jobs"])

_NO_JOB = "no job with this id"
_STORE_DOWN = "the jobs database cannot be reached; retry"

JobId = Annotated[int, Path(ge=1, le=2**63 - 1, description="the job's id")]
StationName = Annotated[str, Field(min_length=1, max_length=64)]


async def get_jobs(request: Request) -> Jobs:
    """The console's jobs service (a coroutine: FastAPI runs plain functions in threads)."""
    jobs: Jobs = request.app.state.jobs
    return jobs


async def _confirmer(principal: Annotated[Principal, Depends(get_principal)]) -> Principal:
    """The MES (jobs) or an operator at the station (drive) may confirm a dwell."""
    if not (principal.may("jobs") or principal.may("drive")):
        raise HTTPException(
            status.HTTP_403_FORBIDDEN,
            detail=f"role {principal.role!r} may not confirm loading; use an mes or operator token",
        )
    return principal


JobsDep = Annotated[Jobs, Depends(get_jobs)]
Confirmer = Annotated[Principal, Depends(_confirmer)]


class JobCreate(BaseModel):
    """``POST /jobs``: carry ``payload_kg`` from ``pickup`` to ``dropoff``."""

    model_config = ConfigDict(extra="forbid")

    pickup: StationName = Field(description="station name (GET /stations)")
    dropoff: StationName = Field(description="another station name")
    payload_kg: FiniteFloat = Field(default=0.0, ge=0, description="load mass in kg (≤ 17)")
    priority: int = Field(default=0, ge=-1_000_000, le=1_000_000, description="higher first")
    external_id: str | None = Field(
        default=None,
        min_length=1,
        max_length=200,
        description="the MES's id: a repeated POST with it returns the existing job (200)",
    )
    deadline: AwareDatetime | None = Field(
        default=None, description="wanted delivery time, ISO 8601 with a time zone"
    )

    def to_spec(self) -> JobSpec:
        """The core value."""
        return JobSpec(
            pickup=self.pickup,
            dropoff=self.dropoff,
            payload_kg=self.payload_kg,
            priority=self.priority,
            external_id=self.external_id,
            deadline_s=self.deadline.timestamp() if self.deadline else None,
        )


class JobHistoryPublic(BaseModel):
    """One step of a job."""

    state: JobState
    at: dt.datetime
    detail: str
    robot: str | None


class JobPublic(BaseModel):
    """A transport job and its history."""

    id: int
    external_id: str | None
    pickup: str
    dropoff: str
    payload_kg: float
    priority: int
    deadline: dt.datetime | None
    state: JobState
    robot: str | None = Field(description="the console (robot) that took the job")
    reason: str = Field(description="why the job failed or was cancelled")
    attempts: int = Field(description="failed tries of the current leg")
    lease_expires_at: dt.datetime | None = Field(
        default=None,
        description="while the job is in progress: when its console's lease runs out unless "
        "renewed; after that another console takes the job over",
    )
    created_at: dt.datetime
    updated_at: dt.datetime
    history: list[JobHistoryPublic]

    @staticmethod
    def of(job: Job) -> JobPublic:
        return JobPublic.model_validate(job_to_dict(job))


class JobsPublic(BaseModel):
    """A page of jobs."""

    items: list[JobPublic]
    total: int = Field(description="jobs matching the filters, over all pages")
    limit: int
    offset: int


class JobConfirm(BaseModel):
    """``POST /jobs/{id}/confirm``: the load is on (or off) the robot."""

    model_config = ConfigDict(extra="forbid")

    state: Literal["loading", "unloading"] | None = Field(
        default=None,
        description="the dwell being confirmed; a confirmation that arrives after the job moved "
        "on is refused (409) instead of confirming the next dwell",
    )


@router.post(
    "",
    operation_id="create_job",
    response_model=JobPublic,
    status_code=status.HTTP_201_CREATED,
    responses={
        200: {"model": JobPublic, "description": "the job this external_id created"},
        **problems(
            {
                409: "a VDA 5050 master owns the robot (CARGA_WORK_SOURCE=vda5050)",
                422: "an unknown station, pickup = dropoff, or a payload over the robot's rating",
                503: _STORE_DOWN,
            }
        ),
    },
)
async def create_job(
    body: JobCreate, request: Request, response: Response, jobs: JobsDep, _: JobsWriter
) -> JobPublic:
    """Queue a transport job (201). A request whose ``external_id`` was seen before returns
    that job with 200 and queues nothing. Unknown stations, pickup = dropoff and payloads over
    the robot's rating are refused with 422 and a message saying what to change; every job is
    refused with 409 while a VDA 5050 master owns the robot (``CARGA_WORK_SOURCE=vda5050``)."""
    refuse_unless_jobs(request, "a transport job")
    job, created = await jobs.create(body.to_spec())
    if not created:
        response.status_code = status.HTTP_200_OK
    response.headers["Location"] = f"/api/v1/jobs/{job.id}"
    return JobPublic.of(job)


@router.get(
    "", operation_id="list_jobs", response_model=JobsPublic, responses=problems({503: _STORE_DOWN})
)
async def list_jobs(
    jobs: JobsDep,
    _: Reader,
    state: Annotated[list[JobState] | None, Query(description="any of these states")] = None,
    robot: str | None = None,
    pickup: str | None = None,
    dropoff: str | None = None,
    external_id: str | None = None,
    limit: Annotated[int, Query(ge=1, le=500)] = 50,
    offset: Annotated[int, Query(ge=0, le=2**31)] = 0,
    order: Literal["newest", "oldest"] = "newest",
) -> JobsPublic:
    """Jobs matching every filter given, newest (or oldest) first, ``limit`` per page."""
    where = JobFilter(tuple(state or ()), robot, pickup, dropoff, external_id)
    items, total = await jobs.find(where, limit, offset, order)
    return JobsPublic(items=[JobPublic.of(j) for j in items], total=total, limit=limit,
                      offset=offset)  # fmt: skip


@router.get(
    "/{job_id}",
    operation_id="get_job",
    response_model=JobPublic,
    responses=problems({404: _NO_JOB, 503: _STORE_DOWN}),
)
async def get_job(job_id: JobId, jobs: JobsDep, _: Reader) -> JobPublic:
    """One job with its history (404 if unknown)."""
    return JobPublic.of(await jobs.get(job_id))


@router.post(
    "/{job_id}/cancel",
    operation_id="cancel_job",
    response_model=JobPublic,
    responses=problems(
        {404: _NO_JOB, 409: "the job has already ended (done or failed)", 503: _STORE_DOWN}
    ),
)
async def cancel_job(job_id: JobId, jobs: JobsDep, who: JobsWriter) -> JobPublic:
    """Cancel a job that has not ended (its robot stops); 409 for a job done or failed.
    Cancelling a cancelled job returns it unchanged."""
    return JobPublic.of(await jobs.cancel(job_id, who.role))


@router.post(
    "/{job_id}/confirm",
    operation_id="confirm_job",
    response_model=JobPublic,
    responses=problems(
        {
            404: _NO_JOB,
            409: "the job is not dwelling at a station, or not in the state confirmed",
            503: _STORE_DOWN,
        }
    ),
)
async def confirm_job(
    job_id: JobId, jobs: JobsDep, who: Confirmer, body: JobConfirm | None = None
) -> JobPublic:
    """Confirm the loading or unloading a job waits for (an operator or the MES); 409 when the
    job is not at a station dwelling."""
    return JobPublic.of(await jobs.confirm(job_id, body.state if body else None, who.role))
