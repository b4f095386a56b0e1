"""The console's jobs: the store, the dispatcher and the events, behind what the API calls."""

from __future__ import annotations

import asyncio
from typing import Literal

from server.jobs.dispatcher import Dispatcher, DispatchOptions
from server.jobs.errors import InvalidJob
from server.jobs.events import JobEvents
from server.jobs.factory import open_store
from server.jobs.lease import HEARTBEAT_S, LEASE_S
from server.jobs.models import Job, JobSpec, JobState
from server.jobs.postgres import STATEMENT_TIMEOUT_S
from server.jobs.store import JobFilter, JobStore
from server.runtime import Runtime
from server.settings import Settings


class Jobs:
    """Accept, list, cancel and confirm jobs; the dispatcher runs them on this robot.

    Args:
        store: the job store.
        runtime: this console's runtime (map stations, robot model, telemetry).
        events: where job changes are published.
        dispatcher: runs jobs on this console's robot.
    """

    def __init__(
        self, store: JobStore, runtime: Runtime, events: JobEvents, dispatcher: Dispatcher
    ) -> None:
        self.store = store
        self.runtime = runtime
        self.events = events
        self.dispatcher = dispatcher

    @classmethod
    async def start(
        cls,
        settings: Settings,
        runtime: Runtime,
        *,
        lease_s: float = LEASE_S,
        heartbeat_s: float = HEARTBEAT_S,
        statement_timeout_s: float = STATEMENT_TIMEOUT_S,
        dispatch: bool = True,
    ) -> Jobs:
        """Open the store the settings name and start the dispatcher and the webhook.

        Args:
            lease_s: wall seconds a console holds a job without renewing it.
            heartbeat_s: wall seconds between renewals (at most ``lease_s / 3``).
            statement_timeout_s: longest PostgreSQL statement (or lock wait).
            dispatch: start the dispatcher; ``False`` when another work source (a VDA 5050
                master) owns the robot: the jobs can be read, but none runs here.
        """
        store = await asyncio.to_thread(
            open_store, settings.database_url, settings.data_dir, statement_timeout_s
        )

        def robot_s() -> float:
            obs = runtime.observation
            return obs.t_s if obs is not None else 0.0

        events = JobEvents(
            runtime.telemetry.publish,
            robot_s,
            settings.jobs_webhook_url,
            settings.jobs_webhook_secret,
        )
        options = DispatchOptions(
            robot_id=settings.console_id,
            dwell_s=settings.jobs_dwell_s,
            auto_confirm=settings.jobs_auto_confirm,
            leg_retries=settings.jobs_leg_retries,
            retry_delay_s=settings.jobs_retry_delay_s,
            battery_min_v=settings.jobs_battery_min_v,
            battery_resume_v=settings.jobs_battery_min_v + 0.5,
            poll_s=settings.jobs_poll_s,
            planner=settings.jobs_planner,
            avoid=settings.jobs_avoid,
            lease_s=lease_s,
            heartbeat_s=heartbeat_s,
        )
        jobs = cls(store, runtime, events, Dispatcher(store, runtime, events, options))
        events.start()
        if dispatch:
            jobs.dispatcher.start()
        return jobs

    async def stop(self) -> None:
        """Stop the dispatcher (a job in progress is resumed at the next start) and the
        webhook, and close the store."""
        await self.dispatcher.stop()
        await self.events.stop()
        await asyncio.to_thread(self.store.close)

    # -- what the API calls -------------------------------------------------------------

    def validate(self, spec: JobSpec) -> None:
        """Refuse unknown stations, one station as both ends, and an overweight load."""
        grid = self.runtime.grid
        known = sorted(grid.stations)
        for role, name in (("pickup", spec.pickup), ("dropoff", spec.dropoff)):
            if name not in grid.stations:
                listed = ", ".join(known) if known else "none"
                raise InvalidJob(
                    f"{role} station {name!r} is not on the map {grid.name!r}; its stations "
                    f"are: {listed} (GET /api/v1/stations)"
                )
        if spec.pickup == spec.dropoff:
            raise InvalidJob(
                f"pickup and dropoff are both {spec.pickup!r}; a job carries a load between two "
                "different stations"
            )
        model = self.runtime.model
        if spec.payload_kg > model.max_payload_kg:
            raise InvalidJob(
                f"payload_kg {spec.payload_kg:g} exceeds the robot's rated payload of "
                f"{model.max_payload_kg:g} kg ({model.name}); split the load into several jobs"
            )

    async def create(self, spec: JobSpec) -> tuple[Job, bool]:
        """Queue a job (``True``), or the job an earlier request with its ``external_id``
        queued (``False``)."""
        self.validate(spec)
        job, created = await asyncio.to_thread(self.store.create, spec)
        if created:
            self.events.job_changed(job, "accepted")
            self.dispatcher.wake()
        return job, created

    async def get(self, job_id: int) -> Job:
        """One job; :class:`JobNotFound` if unknown."""
        return await asyncio.to_thread(self.store.get, job_id)

    async def find(
        self, where: JobFilter, limit: int, offset: int, order: Literal["newest", "oldest"]
    ) -> tuple[list[Job], int]:
        """A page of jobs and the number matching in all."""
        return await asyncio.to_thread(self.store.find, where, limit, offset, order)

    async def cancel(self, job_id: int, by: str) -> Job:
        """Cancel a job; its robot (on whichever console) stops and drops the job."""
        before = await asyncio.to_thread(self.store.get, job_id)
        job = await asyncio.to_thread(self.store.cancel, job_id, f"cancelled by {by}")
        if before.state != "cancelled":
            self.events.job_changed(job, f"cancelled by {by}")
        self.dispatcher.wake()
        return job

    async def confirm(self, job_id: int, state: JobState | None, by: str) -> Job:
        """Confirm the loading or unloading the job waits for."""
        job = await asyncio.to_thread(self.store.confirm, job_id, state, f"confirmed by {by}")
        self.events.job_changed(job, f"{job.state} confirmed by {by}")
        self.dispatcher.wake()
        return job
