"""The navigator's settings and the value types it hands out (events, state, plan requests).

Kept apart from :mod:`core.nav.navigator` so that the pipeline module stays about the cycle;
import them from :mod:`core.nav.navigator`, which re-exports them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from core.avoidance.costmap import CostmapOptions
from core.avoidance.impedance import ImpedanceParams
from core.avoidance.monitor import SpeedLimits
from core.catalogue import DEFAULT_CONTROLLER, DEFAULT_PLANNER
from core.geometry import Pose
from core.localization.base import PoseEstimate
from core.maps.grid import OccupancyGrid
from core.nav.lost import LOST_TURN_RATE_RADPS
from core.robot import P3DX
from core.trajectory import ReferenceSample

#: Replans in a row without getting closer to the goal before a mission fails with "no way to
#: the goal". Every detour replans a few times (each obstacle's echoes grow as the robot nears
#: it), and "closer" is the straight-line distance, which a detour does not shrink: on seeds
#: 1-1000 of ``carga bench missions`` five reached goals needed 8-10 in a row (with 8 allowed
#: they failed), so 12 leaves a margin. A goal walled in all round is given up after 45 s
#: (the test's box; 116 s against 85 s with 8 before the costmap's view cap marked it faster).
MAX_REPLANS = 12

Status = Literal["idle", "planning", "moving", "arrived", "failed", "cancelled"]
Avoidance = Literal["costmap", "impedance", "none"]
EventKind = Literal[
    "planned", "replanned", "blocked", "arrived", "failed", "cancelled", "lost", "relocalized"
]


@dataclass(frozen=True)
class NavigatorConfig:
    """How a mission is planned, tracked and watched.

    Args:
        planner: planner name (``core.planning.PLANNERS``).
        planner_options: extra planner options (``PlanOptions`` fields).
        controller: controller name (``core.control.registry.CONTROLLERS``).
        controller_params: controller parameter overrides.
        avoid: ``costmap`` (mark echoes, replan, slow down), ``impedance`` (the thesis'
            deflection), or ``none``.
        inflate_m: obstacle inflation for planning (robot radius plus a margin).
        clearance_m: plans first try to keep this much more off obstacles, and take the
            ``inflate_m`` plan only where that fails (narrow passages).
        smooth: shortcut polyline plans (A*, straight-edge RRT/RRT*) before timing them,
            unless ``planner_options`` says otherwise.
        max_speed_mps: speed cap of planned references.
        goal_tolerance_m: arrival radius around the goal (of the localized pose). Under
            the 0.15 m station tolerance the missions are judged with on the truth
            (:class:`core.scenarios.judge.StationTolerance`), leaving the rest to the
            localization error.
        goal_heading_tolerance_rad: a goal with a heading (finite ``theta``) is reached only
            within this of it; under the station's 10° for the same reason (the localized
            heading is off the true one by a few degrees). NaN ``theta``: a free heading.
        lag_hold_m: the reference clock waits while the robot is farther behind than this.
        progress_window_s: the distance to the goal must shrink within this time ...
        progress_min_m: ... by at least this much, or the navigator replans.
        max_replans: replans in a row without progress toward the goal before it fails (see
            :data:`MAX_REPLANS`).
        block_lookahead_m: echoes block the path only this far ahead (m along the path); far
            sonar echoes are smeared, and a nearer look is cheap since replans keep speed.
        replan_margin_m: live echoes are grown by this much more for replanning than for the
            path check, so that a new path is not blocked again at once.
        stop_replan_s: standing this long in the collision monitor's stop zone forces a replan.
        off_path_m: a robot this far from its path (costmap avoidance) replans from where it is.
        settle_s: time allowed after the reference ends to come within the goal tolerance.
        contact_keep_s: an obstacle the robot ran into unseen (a stall, :mod:`core.nav.contact`)
            is kept on the planning grid this long (s), then forgotten (it may be moved).
        replan: ``inline`` (plan inside ``step``) or ``deferred`` (leave a request).
        lost_turn_rad: a robot the localizer loses during a mission turns this far on the spot
            (once per lost spell) so its sonars show the filter more of the map, then waits
            (:mod:`core.nav.lost`); 0 stands still at once.
        lost_turn_rate_radps: the lost turn's rate cap.
        impedance_lead_m: in impedance mode the reference runs on its own clock (as in the
            thesis) but waits once it leads the robot by this much path; ``inf`` never waits.
        impedance_guard: in impedance mode the collision monitor still caps the speed (ours;
            ``False`` is the thesis' method alone).
        impedance_unmapped: the deflection reacts only to echoes the map does not explain
            (ours: the plan already keeps off mapped obstacles, and a wall it passes within
            d_div would push the robot off its path; ``False`` reacts to every echo).
        impedance_max_speed_mps: speed cap of planned references in impedance mode: the
            thesis' pace (its planned references ran 7.5-11 m in about 30-34 s); its 0.65 m
            avoidance distance leaves too little room to turn away at more.
        costmap: obstacle-layer options.
        speed_limits: collision-monitor model.
        impedance: impedance-avoidance parameters.
    """

    planner: str = DEFAULT_PLANNER
    planner_options: Mapping[str, Any] = field(default_factory=dict)
    controller: str = DEFAULT_CONTROLLER
    controller_params: Mapping[str, Any] = field(default_factory=dict)
    avoid: Avoidance = "costmap"
    inflate_m: float = P3DX.radius_m + 0.08
    clearance_m: float = 0.15
    smooth: bool = True
    max_speed_mps: float = 0.5
    goal_tolerance_m: float = 0.08
    goal_heading_tolerance_rad: float = math.radians(5.0)
    lag_hold_m: float = 0.35
    progress_window_s: float = 15.0
    progress_min_m: float = 0.15
    max_replans: int = MAX_REPLANS
    block_lookahead_m: float = 1.5
    replan_margin_m: float = 0.05
    stop_replan_s: float = 2.0
    off_path_m: float = 0.5
    settle_s: float = 10.0
    contact_keep_s: float = 120.0
    replan: Literal["inline", "deferred"] = "inline"
    lost_turn_rad: float = 2.0 * math.pi
    lost_turn_rate_radps: float = LOST_TURN_RATE_RADPS
    impedance_lead_m: float = 0.5
    impedance_guard: bool = True
    impedance_unmapped: bool = True
    impedance_max_speed_mps: float = 0.25
    costmap: CostmapOptions = field(default_factory=CostmapOptions)
    speed_limits: SpeedLimits = field(default_factory=SpeedLimits)
    impedance: ImpedanceParams = field(default_factory=ImpedanceParams)

    def __post_init__(self) -> None:
        if self.avoid not in ("costmap", "impedance", "none"):
            raise ValueError(f"avoid must be costmap, impedance or none; got {self.avoid!r}")
        if self.replan not in ("inline", "deferred"):
            raise ValueError(f"replan must be inline or deferred; got {self.replan!r}")
        for name in ("inflate_m", "clearance_m", "max_speed_mps", "goal_tolerance_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be a finite number ≥ 0; got {value}")
        if not 0 < self.goal_heading_tolerance_rad <= math.pi:
            raise ValueError(
                "goal_heading_tolerance_rad must be in (0, π] (π: any heading); got "
                f"{self.goal_heading_tolerance_rad}"
            )
        for name in ("lag_hold_m", "block_lookahead_m", "impedance_lead_m"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"{name} must be ≥ 0; got {getattr(self, name)}")
        if not (math.isfinite(self.lost_turn_rad) and 0 <= self.lost_turn_rad <= 4 * math.pi):
            raise ValueError(
                f"lost_turn_rad must be in [0, 4π] (2π: one full turn); got {self.lost_turn_rad}"
            )
        if not (math.isfinite(self.lost_turn_rate_radps) and self.lost_turn_rate_radps > 0):
            raise ValueError(
                f"lost_turn_rate_radps must be a finite number > 0; got {self.lost_turn_rate_radps}"
            )
        if not (math.isfinite(self.contact_keep_s) and 0 < self.contact_keep_s <= 3600):
            raise ValueError(
                f"contact_keep_s must be in (0, 3600] s (120: two minutes); "
                f"got {self.contact_keep_s}"
            )
        if self.max_speed_mps == 0:
            raise ValueError("max_speed_mps must be > 0")


@dataclass(frozen=True, slots=True)
class NavEvent:
    """Something the operator should hear about."""

    t_s: float
    kind: EventKind
    detail: str


@dataclass(frozen=True, slots=True)
class ReplanRequest:
    """A plan the navigator needs, to be computed off the control loop.

    ``clearance_m`` is the extra inflation tried first and ``fallback_grids`` the last resorts,
    in order (the echoes not grown, then shrunk; while a repeated hold is marked, the same two
    again without it: :data:`core.nav.parts.SHRUNK_FALLBACKS`; see
    :func:`core.nav.planning.compute_plan`).
    """

    grid: OccupancyGrid
    start: Pose
    goal: Pose
    planner: str
    options: Mapping[str, Any]
    reason: str
    clearance_m: float = 0.0
    fallback_grids: tuple[OccupancyGrid, ...] = ()


@dataclass(frozen=True)
class NavState:
    """A snapshot of the navigator for telemetry and the API."""

    status: Status
    reason: str
    mode: Literal["none", "goal", "trajectory"]
    t_s: float
    ref_t_s: float
    pose: Pose | None
    goal: Pose | None
    reference: ReferenceSample | None
    error_m: float
    zone: str
    replans: int
    planner: str
    controller: str
    path: NDArray[np.float64] | None
    localization: PoseEstimate | None = None
