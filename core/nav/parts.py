"""The parts one navigation mission is composed of, and the state they share.

:class:`NavigatorParts` builds a mission's parts from its settings (the avoidance strategy,
the replanning policy, the goal and progress checkers, the path follower, the controller),
holds the pose source and the events, and takes the snapshot for telemetry;
:class:`core.nav.navigator.Navigator` adds what a mission does with them each cycle.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import fields, replace
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from core.avoidance.costmap import ObstacleLayer
from core.control.base import Controller
from core.control.predict import NOMINAL_LAG_S, DrivePredictor
from core.control.registry import controller_spec
from core.geometry import Pose
from core.localization.base import Localizer, OdometryLocalizer, PoseEstimate
from core.maps.grid import OccupancyGrid
from core.messages import Observation
from core.nav.arrival import Arrival, TurnLaw
from core.nav.avoidance import AvoidanceStrategy, make_avoidance
from core.nav.checkers import GoalChecker, ProgressChecker
from core.nav.config import (
    EventKind,
    NavEvent,
    NavigatorConfig,
    NavState,
    ReplanRequest,
    Status,
)
from core.nav.contact import ContactMemory
from core.nav.follower import PathFollower
from core.nav.guards import stopping_distance_m
from core.nav.lost import LostSpell
from core.nav.planning import planner_options
from core.nav.recovery import Trail
from core.nav.replanning import (
    ReplanningPolicy,
)
from core.robot import P3DX, RobotModel
from core.trajectory import Reference

ACTIVE: frozenset[str] = frozenset({"planning", "moving"})
#: The last-resort plan shrinks the echoes by this (see compute_plan).
SHRINK_M = 0.1
#: The fallback grids (``ReplanRequest.fallback_grids``) whose echoes are shrunk by SHRINK_M:
#: the relaxed pair is (as seen, shrunk), with the repeated holds and then without them.
SHRUNK_FALLBACKS: frozenset[int] = frozenset({1, 3})
#: A controller whose correction dies out with the reference's speed (a ``gain_speed_floor_mps``
#: parameter: Kanayama's laws) corrects in a mission as if the reference moved this fast.
GAIN_FLOOR_MPS = 0.15
#: Planned references use this part of the robot's acceleration limits.
LIMIT_FRACTION = 0.8


class NavigatorParts:
    """A navigator's parts and shared state (see the module docstring; the arguments are
    :class:`core.nav.navigator.Navigator`'s).
    """

    def __init__(
        self,
        grid: OccupancyGrid,
        model: RobotModel = P3DX,
        config: NavigatorConfig | None = None,
        cycle_s: float = 0.1,
        localizer: Localizer | None = None,
    ) -> None:
        self.grid = grid
        self.model = model
        self.defaults = config or NavigatorConfig()
        self.config = self.defaults
        self.cycle_s = cycle_s
        self.layer = ObstacleLayer(grid, self.defaults.costmap)
        # references use a part of the robot's acceleration limits, leaving the controller
        # authority to catch up a lag (a robot that lags a reference decelerating at the
        # full limit cannot stop where the reference stops)
        self._planning_model = replace(
            model,
            accel_mps2=LIMIT_FRACTION * model.accel_mps2,
            rot_accel_radps2=LIMIT_FRACTION * model.rot_accel_radps2,
        )
        self.localizer: Localizer = localizer if localizer is not None else OdometryLocalizer()
        self.turn_law = TurnLaw.for_robot(model)
        self._pending: ReplanRequest | None = None
        #: the latest plan request (its grids: the map and echoes), for a plan made inline
        self._request: ReplanRequest | None = None
        self._events: list[NavEvent] = []
        self._localization: PoseEstimate | None = None
        self.lost = LostSpell()
        self.contacts = ContactMemory(grid, model)  # felt obstacles outlive a mission
        #: where the robot's footprint has been (odometric frame), which a robot without
        #: sonars behind its axle may back over; it outlives a mission like the ground does
        self.swept = Trail()
        #: the drive (set-points, wheels, the command in flight), fed every report and every
        #: command sent, for the forward guard's braking path; it outlives a mission too
        self.drive = DrivePredictor(model, cycle_s, NOMINAL_LAG_S)
        self._reset_mission("idle", "")

    # -- mission control -------------------------------------------------------------

    def _reset_mission(self, status: Status, reason: str) -> None:
        c = self.config
        self.status: Status = status
        self.reason = reason
        self.mode: Literal["none", "goal", "trajectory"] = "none"
        self.goal: Pose | None = None
        self.controller: Controller | None = None
        self.follower = PathFollower(self._planning_model, c.speed_limits)
        self.avoidance: AvoidanceStrategy = make_avoidance(
            c, self.grid, self.layer, self.model, self.drive
        )
        self.replanning = ReplanningPolicy(c, self.model, self.grid, self.layer)
        self.goal_checker = GoalChecker(c.goal_tolerance_m, c.goal_heading_tolerance_rad)
        self.arrival: Arrival | None = None  # the final turn, once in position
        self.progress = ProgressChecker(c.progress_window_s, c.progress_min_m, c.settle_s)
        self._zone = "clear"
        self._shrink_m = 0.0  # the echoes the current plan was made on were shrunk by this
        self._last: Observation | None = None
        self._hold_until = -math.inf

    @property
    def pending(self) -> ReplanRequest | None:
        """The plan the navigator waits for (deferred replanning), to be computed off the loop
        and handed back to :meth:`accept_plan`; ``None`` when it waits for none."""
        return self._pending

    @property
    def reference(self) -> Reference | None:
        """The reference being tracked (a timed path or an anchored trajectory)."""
        return self.follower.reference

    @property
    def path(self) -> NDArray[np.float64] | None:
        """The path being followed, (N, 3) poses (``None`` for a formula trajectory)."""
        return self.follower.path

    @property
    def ref_t(self) -> float:
        """The reference clock (s of reference time)."""
        return self.follower.ref_t

    @property
    def replans(self) -> int:
        """Replans of the current mission."""
        return self.replanning.replans

    @property
    def zone(self) -> str:
        """Where the latest command left the robot: ``clear``, ``slow``, ``stop``, ``deflect``
        (impedance), ``wait`` (after a failed replan), ``turn`` (the final turn to the goal's
        heading) or ``lost`` (localization)."""
        return self._zone

    @property
    def observation(self) -> Observation | None:
        """The latest report the navigator stepped on, its pose on the map."""
        return self._last

    def _event(self, kind: EventKind, detail: str) -> None:
        t = self._last.t_s if self._last else 0.0
        self._events.append(NavEvent(t, kind, detail))

    def drain_events(self) -> list[NavEvent]:
        """Events since the last call, oldest first."""
        out, self._events = self._events, []
        return out

    def _configure(self, overrides: Mapping[str, Any]) -> None:
        self.config = replace(self.defaults, **dict(overrides))
        self.layer = ObstacleLayer(self.grid, self.config.costmap)

    def _new_controller(self, start: Pose) -> Controller:
        c = self.config
        spec = controller_spec(c.controller)
        params = dict(c.controller_params)
        floor = "gain_speed_floor_mps"
        if floor in {f.name for f in fields(spec.params)} and floor not in params:
            # the governed clock slows the reference to a crawl near obstacles, where a
            # correction ∝ v_r (Kanayama's) would die out: keep it at a walking pace
            params[floor] = GAIN_FLOOR_MPS
        ctrl = spec.create(self.model, self.cycle_s, params)
        self.avoidance.attach(ctrl)
        ctrl.reset(start)
        return ctrl

    def plan_request(self, start: Pose, goal: Pose, reason: str = "goal") -> ReplanRequest:
        """What to plan to reach ``goal`` from ``start`` on the map plus the live echoes.

        A goal with a free heading (NaN) is planned to the heading of the straight line from
        ``start`` (planners need one; the goal checker does not ask for it)."""
        c, avoid = self.config, self.avoidance
        if not math.isfinite(goal.theta):
            goal = Pose(goal.x, goal.y, math.atan2(goal.y - start.y, goal.x - start.x))
        # what the robot ran into unseen is on every grid, except where the plan starts; where
        # the monitor held it twice too, but last the fallbacks try such a gap again (it may be
        # the only way; before the holds closed it the robot sometimes got through)
        clear_m = c.inflate_m + c.clearance_m + self.grid.resolution_m

        def felt(grid: OccupancyGrid, holds: bool = True) -> OccupancyGrid:
            return self.contacts.mark(grid, clear_of=start, clear_m=clear_m, holds=holds)

        grid = felt(avoid.obstacles(c.replan_margin_m))
        relaxed = (avoid.obstacles(), avoid.obstacles(-SHRINK_M))
        fallbacks = tuple(felt(g) for g in relaxed)
        if self.contacts.holding():
            fallbacks += tuple(felt(g, holds=False) for g in relaxed)
        options = planner_options(c)
        self._request = ReplanRequest(
            grid, start, goal, c.planner, options, reason, c.clearance_m,
            fallbacks if avoid.replans_when_blocked else (),
        )  # fmt: skip
        return self._request

    def cancel(self, reason: str = "cancelled by the operator") -> None:
        """Stop the mission; the robot is commanded to rest."""
        if self.status in ACTIVE:
            self.status, self.reason, self._pending = "cancelled", reason, None
            self._event("cancelled", reason)

    def fail(self, reason: str) -> None:
        """End the mission as failed, with the reason."""
        self.status, self.reason, self._pending = "failed", reason, None
        self._event("failed", reason)

    def _arrived(self, obs: Observation, reason: str) -> None:
        """The mission is over at the goal; the event says how far off the estimate stands."""
        assert self.goal is not None
        self.status, self.reason = "arrived", reason
        dist = math.hypot(self.goal.x - obs.pose.x, self.goal.y - obs.pose.y)
        detail = f"{dist:.3f} m from the goal"
        if math.isfinite(self.goal.theta):
            off = abs(self.goal_checker.heading_error_rad(self.goal, obs.pose))
            detail += f", heading {math.degrees(off):.1f}° off"
        self._event("arrived", detail + (f"; {reason}" if reason else ""))

    def stopping_distance_m(self, v_mps: float) -> float:
        """How far the robot runs at ``v_mps`` before it can stand still."""
        return stopping_distance_m(v_mps, self.model.accel_mps2)

    def to_map(self, obs: Observation) -> Observation:
        """``obs`` (odometric) with its pose moved onto the map by the latest frame correction;
        the localizer is not updated (that is :meth:`step`'s)."""
        return replace(obs, pose=self.localizer.estimate.map_from_odom.compose(obs.pose))

    def sonar_poses(self, count: int) -> Sequence[tuple[float, float, float]]:
        """The poses of ``count`` reported ranges: the whole ring (16) or the front ring."""
        if count == len(self.model.sonar_poses):
            return self.model.sonar_poses
        return self.model.front_sonar_poses[:count]

    # -- telemetry --------------------------------------------------------------------

    def state(self) -> NavState:
        """A snapshot for telemetry."""
        return NavState(
            status=self.status,
            reason=self.reason,
            mode=self.mode,
            t_s=self._last.t_s if self._last else 0.0,
            ref_t_s=self.ref_t,
            pose=self._last.pose if self._last else None,
            goal=self.goal,
            reference=self.follower.sample,
            error_m=self.follower.error_m,
            zone=self._zone,
            replans=self.replans,
            planner=self.config.planner,
            controller=self.config.controller,
            path=self.path,
            localization=self._localization,
        )
