"""The mission run logs of the live runtime, written off the control loop.

Opening a log prunes old runs (reads every run's summary) and each row is a disk write; on a
slow or full disk either would stall the loop that drives the robot. So the loop only hands
rows over, and one writer thread does every file operation in order. A disk fault turns
logging off for that run (:mod:`server.runlog`) and is reported once through ``on_failure``,
called on the loop.
"""

from __future__ import annotations

import asyncio
import logging
import math
import time
import uuid
from collections.abc import Callable, Mapping
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any

from core.geometry import Pose
from core.messages import DriveCommand, Observation
from core.nav.config import NavState
from server.runlog import RunInfo, RunLog, RunStore

log = logging.getLogger("carga.runtime.runs")

#: Rows handed to the writer thread in one go (a second of ticks at 10 Hz).
ROWS_PER_BATCH = 10


def new_run_id() -> str:
    """A run's id: when it started (local time, sortable by eye) and a random suffix."""
    return time.strftime("%Y%m%d-%H%M%S-") + uuid.uuid4().hex[:6]


class RunRecorder:
    """Logs the current mission's ticks through a writer thread.

    Args:
        store: where runs are kept.
        on_failure: told (on the event loop) why logging was turned off for a run.
    """

    def __init__(self, store: RunStore, on_failure: Callable[[str], None]) -> None:
        self.store = store
        self._on_failure = on_failure
        self._writer = ThreadPoolExecutor(1, thread_name_prefix="carga-runlog")
        self._run: Future[RunLog] | None = None
        self._rows: list[dict[str, Any]] = []
        self._loop: asyncio.AbstractEventLoop | None = None

    @property
    def recording(self) -> bool:
        """A mission's run is open."""
        return self._run is not None

    def open(self, kind: str, config: Mapping[str, Any], goal: Pose | None) -> str:
        """Start the run of a new mission (the previous one must be closed); returns its id."""
        self._loop = asyncio.get_running_loop()
        info = RunInfo(
            id=new_run_id(),
            kind=kind,
            started_at=time.time(),
            planner=str(config["planner"]),
            controller=str(config["controller"]),
            goal={"x": goal.x, "y": goal.y, "theta": goal.theta} if goal else None,
        )
        self._run = self._submit(self.store.open, info, self._failed_in_writer)
        return info.id

    def _submit(self, fn: Callable[..., Any], *args: Any) -> Future[Any]:
        job = self._writer.submit(fn, *args)
        job.add_done_callback(_log_fault)
        return job

    def _failed_in_writer(self, why: str) -> None:
        if self._loop is not None and not self._loop.is_closed():
            self._loop.call_soon_threadsafe(self._on_failure, why)

    def write(
        self, obs: Observation, cmd: DriveCommand, s: NavState, true_pose: Pose | None
    ) -> None:
        """Log one tick of the open run (``obs`` on the map)."""
        if self._run is None:
            return
        self._rows.append(tick_row(obs, cmd, s, true_pose))
        if len(self._rows) >= ROWS_PER_BATCH:
            self._flush()

    def _flush(self) -> None:
        assert self._run is not None
        rows, self._rows = self._rows, []
        self._submit(_write_rows, self._run, rows)

    def close(self, status: str, reason: str) -> None:
        """Finish the open run with the mission's outcome (no-op without one)."""
        if self._run is None:
            return
        if self._rows:
            self._flush()
        opened, self._run = self._run, None
        self._submit(_close_run, opened, status, reason)

    def shutdown(self) -> None:
        """Write what is queued and stop the writer thread (waits for the disk)."""
        self._writer.shutdown(wait=True)


def _log_fault(job: Future[Any]) -> None:
    """A writer job raised what the run log does not catch (a bug): say so."""
    if job.cancelled():
        return
    err = job.exception()
    if err is not None:
        log.error("run log job failed", exc_info=err)


def _write_rows(opened: Future[RunLog], rows: list[dict[str, Any]]) -> None:
    """In the writer thread: the run was opened by an earlier job of the same thread."""
    run = opened.result()
    for row in rows:
        run.write(row)


def _close_run(opened: Future[RunLog], status: str, reason: str) -> None:
    opened.result().close(status, reason)


def tick_row(
    obs: Observation, cmd: DriveCommand, s: NavState, true_pose: Pose | None
) -> dict[str, Any]:
    """One tick as a run-log row (:data:`server.runlog.COLUMNS`)."""
    ref, est = s.reference, s.localization
    odom = obs.pose if est is None else est.map_from_odom.inverse().compose(obs.pose)
    return {
        "t_s": obs.t_s,
        "status": s.status,
        "ref_x_m": ref.x_m if ref else math.nan,
        "ref_y_m": ref.y_m if ref else math.nan,
        "ref_theta_rad": ref.theta_rad if ref else math.nan,
        "odom_x_m": odom.x,
        "odom_y_m": odom.y,
        "odom_theta_rad": odom.theta,
        "map_x_m": obs.pose.x,
        "map_y_m": obs.pose.y,
        "map_theta_rad": obs.pose.theta,
        "loc_status": est.status if est is not None else "",
        "loc_std_xy_m": est.std_xy_m if est is not None else math.nan,
        "true_x_m": true_pose.x if true_pose is not None else math.nan,
        "true_y_m": true_pose.y if true_pose is not None else math.nan,
        "true_theta_rad": true_pose.theta if true_pose is not None else math.nan,
        "cmd_v_mps": cmd.v_mps,
        "cmd_omega_radps": cmd.omega_radps,
        "left_mps": obs.left_mps,
        "right_mps": obs.right_mps,
        "error_m": s.error_m,
        "zone": s.zone,
        "sonar_m": obs.sonar_ranges_m,
    }
