"""Typed telemetry: the messages the runtime publishes, one frozen dataclass per kind.

The runtime builds a :class:`TickMessage` per tick and an :class:`EventMessage` per event and
publishes their JSON form (:func:`to_wire`, plain dicts: the WebSocket sends them as they are,
other publishers such as the job dispatcher add their own ``{"type": "job"}`` dicts to the same
stream). Readers of the stream (the scene, the VDA 5050 bridge, tests) turn a dict back into a
typed message with :func:`from_wire`, so no one reads telemetry by string keys. The field names
are the wire names; units are in the names.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray
from pydantic import TypeAdapter

from core.geometry import Pose
from core.localization.base import LocalizationStatus, PoseEstimate
from core.messages import DriveCommand, Observation
from core.nav.config import NavState

#: One particle on the wire: x (m), y (m), θ (rad) on the map.
Particle = tuple[float, float, float]


@dataclass(frozen=True, slots=True)
class CommandSent:
    """The body velocity command the tick sent (zero while e-stopped)."""

    v_mps: float
    omega_radps: float


@dataclass(frozen=True, slots=True)
class Belief:
    """The localizer's belief at a tick.

    Args:
        t_s: robot time of the report it was made from.
        pose: estimated pose on the map.
        covariance: 3 × 3 of (x m, y m, θ rad), row by row.
        status: ``localized``, ``uncertain`` or ``lost``.
        score: 0–1 agreement of the sonars with the map (``None`` where not measured).
        std_xy_m: the larger standard deviation of the position.
        std_theta_rad: standard deviation of the heading.
        particles: a decimated cloud of map poses (``None`` on ticks that carry none).
    """

    t_s: float
    pose: Pose
    covariance: tuple[tuple[float, float, float], ...]
    status: LocalizationStatus
    score: float | None
    std_xy_m: float
    std_theta_rad: float
    particles: tuple[Particle, ...] | None = None

    @classmethod
    def of(cls, est: PoseEstimate, particles: NDArray[np.float64] | None = None) -> Belief:
        """The belief of an estimate, with ``particles`` ((N, 3) map poses) if given."""
        cloud = None
        if particles is not None:
            cloud = tuple((float(p[0]), float(p[1]), float(p[2])) for p in particles)
        cov = tuple((float(r[0]), float(r[1]), float(r[2])) for r in est.covariance)
        return cls(
            t_s=est.t_s,
            pose=est.pose,
            covariance=cov,
            status=est.status,
            score=est.score if math.isfinite(est.score) else None,
            std_xy_m=est.std_xy_m,
            std_theta_rad=est.std_theta_rad,
            particles=cloud,
        )


@dataclass(frozen=True, slots=True)
class TickMessage:
    """One control tick: the robot's report, the navigator's state, the command, the belief.

    Args:
        seq: tick number since the runtime started.
        wall_s: host monotonic time of the tick (s).
        t_s: robot time of the report.
        status: the mission's status (``idle``, ``planning``, ``moving``, ``arrived``, …).
        reason: why it failed or was cancelled.
        mode: ``none``, ``goal`` or ``trajectory``.
        pose: the robot's pose on the map (localized).
        true_pose: the simulated robot's true pose (``None`` on a real robot).
        reference: the reference pose being tracked.
        goal: the mission's goal.
        error_m: tracking error.
        v_mps: measured forward speed.
        omega_radps: measured turn rate.
        left_mps: measured left wheel speed.
        right_mps: measured right wheel speed.
        cmd: the command sent.
        sonar_m: one range per sonar (``None``: no echo).
        battery_v: battery voltage.
        stalled: a motor stalled.
        zone: where avoidance left the robot (``clear``, ``slow``, ``stop``, ``lost``, …).
        replans: replans of the mission.
        estopped: the robot is emergency-stopped.
        link_ok: the robot link is up.
        localization: the localizer's belief (``None`` before the first report).
    """

    seq: int
    wall_s: float
    t_s: float
    status: str
    reason: str
    mode: str
    pose: Pose
    true_pose: Pose | None
    reference: Pose | None
    goal: Pose | None
    error_m: float
    v_mps: float
    omega_radps: float
    left_mps: float
    right_mps: float
    cmd: CommandSent
    sonar_m: tuple[float | None, ...]
    battery_v: float
    stalled: bool
    zone: str
    replans: int
    estopped: bool
    link_ok: bool
    localization: Belief | None = None
    type: Literal["tick"] = "tick"

    @classmethod
    def of(
        cls,
        seq: int,
        wall_s: float,
        obs: Observation,
        cmd: DriveCommand,
        state: NavState,
        *,
        true_pose: Pose | None,
        estopped: bool,
        link_ok: bool,
        particles: NDArray[np.float64] | None = None,
    ) -> TickMessage:
        """The tick of report ``obs`` (on the map), command ``cmd`` and snapshot ``state``."""
        ref = state.reference
        est = state.localization
        return cls(
            seq=seq,
            wall_s=wall_s,
            t_s=obs.t_s,
            status=state.status,
            reason=state.reason,
            mode=state.mode,
            pose=obs.pose,
            true_pose=true_pose,
            reference=Pose(ref.x_m, ref.y_m, ref.theta_rad) if ref is not None else None,
            goal=state.goal,
            error_m=state.error_m,
            v_mps=obs.v_mps,
            omega_radps=obs.omega_radps,
            left_mps=obs.left_mps,
            right_mps=obs.right_mps,
            cmd=CommandSent(cmd.v_mps, cmd.omega_radps),
            sonar_m=tuple(r if math.isfinite(r) else None for r in obs.sonar_ranges_m),
            battery_v=obs.battery_v,
            stalled=obs.stalled,
            zone=state.zone,
            replans=state.replans,
            estopped=estopped,
            link_ok=link_ok,
            localization=Belief.of(est, particles) if est is not None else None,
        )


#: Kinds of runtime events besides the navigator's own (planned, arrived, failed, lost, …).
RuntimeEventKind = Literal["link", "watchdog", "estop", "reset", "runlog", "planning"]


@dataclass(frozen=True, slots=True)
class EventMessage:
    """Something happened: the navigator's events (``planned``, ``arrived``, ``failed``,
    ``lost``, …), the runtime's (``link``, ``watchdog``, ``estop``, ``reset``, ``runlog``,
    ``planning``) and the dispatcher's (``dispatch``).

    Args:
        t_s: robot time it happened at.
        kind: what happened.
        detail: a sentence for the operator.
    """

    t_s: float
    kind: str
    detail: str
    type: Literal["event"] = "event"


TelemetryMessage = TickMessage | EventMessage

_WIRE: TypeAdapter[TelemetryMessage] = TypeAdapter(TelemetryMessage)


def to_wire(message: TelemetryMessage) -> dict[str, Any]:
    """The JSON-ready dict of ``message`` (poses as ``{"x", "y", "theta"}``)."""
    wire: dict[str, Any] = _WIRE.dump_python(message)
    return wire


def from_wire(wire: Mapping[str, Any]) -> TelemetryMessage | None:
    """The typed message of a published dict; ``None`` for kinds the runtime does not publish
    (``job`` messages of the dispatcher). Raises :class:`pydantic.ValidationError` for a tick
    or event that does not have the documented shape."""
    if wire.get("type") not in ("tick", "event"):
        return None
    return _WIRE.validate_python(dict(wire))
