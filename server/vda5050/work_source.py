"""Where a console takes its work from: the MES jobs queue or a VDA 5050 master, one at a time.

Two sources driving one robot would fight over it (a job's leg replaced by an order's, and the
other way round), so a console has exactly one (issue 15, item 6). The other source is
refused with a reason: REST goals, trajectories and jobs with 409 while a master owns the
robot; orders with an ``orderError`` while the jobs queue does. An operator's stop, e-stop and
teleoperation are never refused: they are reported to the master instead
(``operatingMode``, ``safetyState``).
"""

from __future__ import annotations

from typing import Any, Literal

from fastapi import HTTPException, Request, status

from core.errors import CargaError
from server.settings import SettingsError, WorkSourceChoice

WorkSource = Literal["jobs", "vda5050"]


class WorkSourceError(SettingsError):
    """``CARGA_WORK_SOURCE=vda5050`` without a broker to take orders from."""


def resolve_work_source(choice: WorkSourceChoice, broker: str) -> WorkSource:
    """The console's work source from the setting and the VDA 5050 broker URL.

    Args:
        choice: ``CARGA_WORK_SOURCE`` (``auto``, ``jobs`` or ``vda5050``).
        broker: ``CARGA_VDA5050_BROKER`` (empty: no VDA 5050 link).

    Raises:
        WorkSourceError: ``vda5050`` was asked for with no broker set.
    """
    if choice == "auto":
        return "vda5050" if broker else "jobs"
    if choice == "vda5050" and not broker:
        raise WorkSourceError(
            "CARGA_WORK_SOURCE=vda5050 needs a broker to take orders from: set "
            "CARGA_VDA5050_BROKER=mqtt://host:port, or CARGA_WORK_SOURCE=jobs"
        )
    return choice


def owner_detail(source: WorkSource, refused: str) -> str:
    """Why ``refused`` (what was asked) cannot be done while ``source`` owns the robot."""
    if source == "vda5050":
        return (
            f"{refused} refused: this console takes its work from a VDA 5050 master control "
            "(CARGA_WORK_SOURCE=vda5050), which owns the robot; send the work as a VDA 5050 "
            "order, or restart the console with CARGA_WORK_SOURCE=jobs. Stop, e-stop and "
            "teleoperation still work"
        )
    return (
        f"{refused} refused: this console takes its work from the MES jobs queue "
        "(CARGA_WORK_SOURCE=jobs); submit a transport job (POST /api/v1/jobs), or restart the "
        "console with CARGA_WORK_SOURCE=vda5050"
    )


def app_work_source(app: Any) -> WorkSource:
    """The work source of ``app`` (``jobs`` if the app set none)."""
    source: WorkSource = getattr(app.state, "work_source", "jobs")
    return source


def console_work_source(request: Request) -> WorkSource:
    """The work source of the app serving ``request`` (``jobs`` if the app set none)."""
    return app_work_source(request.app)


class WorkSourceBusy(CargaError, RuntimeError):
    """Work from the console itself (REST, the scene) while a VDA 5050 master owns the robot."""


def check_jobs_source(source: WorkSource, refused: str) -> None:
    """Refuse console-given work (``refused`` names it) unless the jobs queue is the source.

    Raises:
        WorkSourceBusy: the work source is ``vda5050``; the message names the owner.
    """
    if source != "jobs":
        raise WorkSourceBusy(owner_detail(source, refused))


def refuse_unless_jobs(request: Request, refused: str) -> None:
    """409 with the owner named when a VDA 5050 master owns the robot.

    Args:
        request: the REST request.
        refused: what it asked for, as the answer names it (``a navigation goal``).

    Raises:
        HTTPException: 409 ``Conflict`` while the work source is ``vda5050``.
    """
    try:
        check_jobs_source(console_work_source(request), refused)
    except WorkSourceBusy as err:
        raise HTTPException(status.HTTP_409_CONFLICT, detail=str(err)) from None
