"""Avoidance strategies: how the navigator reacts to what its sonars see.

One small protocol, three strategies chosen by ``NavigatorConfig.avoid``:

* ``costmap``: echoes are marked in a log-odds layer over the map; plans are made on the map
  plus the layer, blocked paths are replanned, the collision monitor slows or stops the robot
  and, on a planned path, the reference clock with it;
* ``impedance``: the thesis' deflection of the command away from unexplained echoes, the
  reference running on its own clock, with the collision monitor as a guard (an option);
* ``none``: the command as the controller gives it.

A strategy owns its per-cycle update, its command filter, its factor on the reference clock,
whether it replans on blocked paths, the grid plans are made on, and its speed cap.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from core.avoidance.costmap import ObstacleLayer
from core.avoidance.impedance import ImpedanceFilter
from core.avoidance.monitor import limit_speed
from core.control.base import Controller
from core.control.predict import DrivePredictor
from core.maps.grid import OccupancyGrid
from core.messages import DriveCommand, Observation
from core.nav.clock import ClockView, lag_rate, lead_rate
from core.nav.config import NavigatorConfig
from core.nav.guards import (
    FORWARD_CLEARANCE_M,
    MIN_REVERSE_CLEARANCE_M,
    REVERSE_CLEARANCE_M,
    arc_blocked,
    braking_poses,
    braking_reach_m,
    clearance_kept_m,
    face_first,
    measured_drive,
    sees_behind,
    stopping_distance_m,
    unexplained,
)
from core.robot import RobotModel, saturate_body
from core.trajectory import ReferenceSample

#: Sonar poses (x_m, y_m, theta_rad) on the robot, one per reported range.
SonarPoses = Sequence[tuple[float, float, float]]
#: Farthest range the map's predicted sonar ranges are cast to (m).
EXPECTED_RANGE_M = 5.0


@runtime_checkable
class FiltersVelocity(Protocol):
    """A controller that takes a filter on its world-velocity output (the thesis' XY PID,
    where the impedance deflection of eq. 52 acts)."""

    velocity_filter: Callable[[float, float], tuple[float, float]] | None


class AvoidanceStrategy(Protocol):
    """One way of reacting to echoes (see the module docstring)."""

    #: The strategy marks echoes and replans around what blocks the path.
    replans_when_blocked: bool
    #: Speed cap of planned references (m/s).
    max_speed_mps: float

    def attach(self, controller: Controller) -> None:
        """Wire the strategy into a new mission's controller (if it acts inside it)."""
        ...

    def observe(self, obs: Observation, sonar: SonarPoses) -> None:
        """Take this cycle's ranges (the navigator calls it every cycle, moving or not)."""
        ...

    def obstacles(self, margin_m: float = 0.0) -> OccupancyGrid:
        """What plans are made on: the map, plus the marked echoes grown by ``margin_m``."""
        ...

    def clock_rate(self, view: ClockView) -> float:
        """How fast the reference clock of a planned path runs (1 real time, 0 held)."""
        ...

    def mapped(
        self, obs: Observation, sonar: SonarPoses
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The map's predicted range per sonar at the robot's pose, and the ray angle."""
        ...

    def reference_rate(
        self,
        sample: ReferenceSample,
        obs: Observation,
        ranges: Sequence[float],
        sonar: SonarPoses,
    ) -> tuple[float, bool]:
        """A factor on the clock from the echoes ahead of the *reference's* motion, and
        whether they stop it."""
        ...

    def filter(
        self,
        cmd: DriveCommand,
        obs: Observation,
        ranges: Sequence[float],
        sonar: SonarPoses,
    ) -> tuple[DriveCommand, str]:
        """The command made safe, and the zone it leaves the robot in (``clear``, ``slow``,
        ``stop``, ``deflect``)."""
        ...


class _Base:
    """What the strategies share: the map, the obstacle layer, the robot and the settings."""

    replans_when_blocked = False

    def __init__(
        self,
        config: NavigatorConfig,
        grid: OccupancyGrid,
        layer: ObstacleLayer,
        model: RobotModel,
        drive: DrivePredictor | None = None,
    ) -> None:
        self.config, self.grid, self.layer, self.model = config, grid, layer, model
        self.max_speed_mps = config.max_speed_mps
        #: the navigator's model of the drive, fed every report and command (None: the
        #: forward guard starts one from the measured motion each cycle)
        self.drive = drive

    def attach(self, controller: Controller) -> None:
        """Nothing to wire."""

    def observe(self, obs: Observation, sonar: SonarPoses) -> None:
        """Nothing to update."""

    def obstacles(self, margin_m: float = 0.0) -> OccupancyGrid:
        """The map alone."""
        return self.grid

    def clock_rate(self, view: ClockView) -> float:
        """Slow to a stop as the robot falls behind (see :func:`core.nav.clock.lag_rate`)."""
        return lag_rate(view, self.config.lag_hold_m)

    def reference_rate(
        self,
        sample: ReferenceSample,
        obs: Observation,
        ranges: Sequence[float],
        sonar: SonarPoses,
    ) -> tuple[float, bool]:
        """No factor."""
        return 1.0, False

    def filter(
        self,
        cmd: DriveCommand,
        obs: Observation,
        ranges: Sequence[float],
        sonar: SonarPoses,
    ) -> tuple[DriveCommand, str]:
        """``cmd`` unchanged."""
        return cmd, "clear"

    def mapped(
        self, obs: Observation, sonar: SonarPoses
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The map's predicted sonar ranges at the robot's pose."""
        return self.layer.expected_ranges(obs.pose, sonar, EXPECTED_RANGE_M)

    def guard_reverse(
        self, cmd: DriveCommand, obs: Observation, sonar: SonarPoses
    ) -> tuple[DriveCommand, bool]:
        """Stop a reverse command whose arc comes nearer than the reverse clearance to what the
        strategy knows (the map, the marked echoes) within its stopping distance, and say
        whether it stopped it. Whatever sonars look backwards: the front ring alone cannot see
        there, and the rear ring misses a wall met at a grazing angle (the 200-leg shift backed
        into a mapped wall at 0.6 m/s with all 16 sonars)."""
        if cmd.v_mps >= 0:
            return cmd, False
        reach = stopping_distance_m(-cmd.v_mps, self.model.accel_mps2)
        reach += self.config.speed_limits.margin_m + 0.05
        grid, radius_m = self.obstacles(), self.model.radius_m
        clearance_m = clearance_kept_m(
            grid, obs.pose, radius_m, REVERSE_CLEARANCE_M, MIN_REVERSE_CLEARANCE_M
        )
        if arc_blocked(grid, obs.pose, cmd, reach, radius_m + clearance_m):
            return DriveCommand(0.0, cmd.omega_radps), True
        return cmd, False

    def guard_forward(self, cmd: DriveCommand, obs: Observation) -> tuple[DriveCommand, bool]:
        """Stop a forward command whose arc meets the map within its stopping distance (a
        mapped corner the sonars meet at a grazing angle), or after which the robot could not
        brake clear of the map while its turn rate ramps (:func:`braking_poses`), and say
        whether it stopped it."""
        if cmd.v_mps <= 0:
            return cmd, False
        reach = stopping_distance_m(cmd.v_mps, self.model.accel_mps2)
        radius_m = self.model.radius_m
        clearance_m = clearance_kept_m(self.grid, obs.pose, radius_m, FORWARD_CLEARANCE_M, 0.0)
        if arc_blocked(self.grid, obs.pose, cmd, reach, radius_m + clearance_m):
            return DriveCommand(0.0, cmd.omega_radps), True
        if obs.v_mps <= 0.0:
            return cmd, False
        moving = (obs.v_mps, obs.omega_radps)
        drive = self.drive or measured_drive(moving, cmd, self.model)
        near_m = radius_m + clearance_m + braking_reach_m(cmd, drive)
        if not self.grid.collides_circle(obs.pose.x, obs.pose.y, near_m):
            return cmd, False  # nothing mapped within reach of any way it could brake
        for p in braking_poses(obs.pose, cmd, drive):
            if self.grid.collides_circle(p.x, p.y, radius_m + clearance_m):
                return DriveCommand(0.0, cmd.omega_radps), True
        return cmd, False

    def monitor(
        self, cmd: DriveCommand, obs: Observation, ranges: Sequence[float], sonar: SonarPoses
    ) -> tuple[DriveCommand, str]:
        """The collision monitor's limit on ``cmd``, then the reverse and forward map guards."""
        moving = (obs.v_mps, obs.omega_radps)
        limits = self.config.speed_limits
        limited = limit_speed(cmd, ranges, sonar, limits, moving, self.mapped(obs, sonar))
        guarded, stopped = self.guard_reverse(limited.command, obs, sonar)
        if not stopped:
            guarded, stopped = self.guard_forward(guarded, obs)
        return guarded, "stop" if stopped else limited.zone


class NoAvoidance(_Base):
    """The controller's command as it is."""


class CostmapAvoidance(_Base):
    """Echoes marked on a layer over the map, replanning, and the collision monitor."""

    replans_when_blocked = True

    def observe(self, obs: Observation, sonar: SonarPoses) -> None:
        """Mark (and clear) this cycle's echoes."""
        if obs.sonar_ranges_m:
            self.layer.update(obs.t_s, obs.pose, obs.sonar_ranges_m, sonar)

    def obstacles(self, margin_m: float = 0.0) -> OccupancyGrid:
        """The map plus the marked echoes grown by ``margin_m`` (shrunk if negative)."""
        return self.layer.combined(margin_m)

    def mapped(
        self, obs: Observation, sonar: SonarPoses
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The map's predicted ranges, as the layer update cast them this cycle."""
        if self.layer.last_expected is not None:
            return self.layer.last_expected
        return super().mapped(obs, sonar)

    def reference_rate(
        self,
        sample: ReferenceSample,
        obs: Observation,
        ranges: Sequence[float],
        sonar: SonarPoses,
    ) -> tuple[float, bool]:
        """The monitor's speed factor on the reference's own motion (not the command's, so
        the rate does not feed back on the command it produces)."""
        if not obs.sonar_ranges_m:
            return 1.0, False
        ahead = limit_speed(
            DriveCommand(sample.v_mps, sample.omega_radps),
            ranges, sonar, self.config.speed_limits, None, self.mapped(obs, sonar),
        )  # fmt: skip
        return ahead.scale, ahead.zone == "stop"

    def filter(
        self,
        cmd: DriveCommand,
        obs: Observation,
        ranges: Sequence[float],
        sonar: SonarPoses,
    ) -> tuple[DriveCommand, str]:
        """The collision monitor's limit and the map guards."""
        if not ranges:
            return cmd, "clear"
        return self.monitor(cmd, obs, ranges, sonar)


class ImpedanceAvoidance(_Base):
    """The thesis' impedance deflection (see :mod:`core.avoidance.impedance`)."""

    def __init__(
        self,
        config: NavigatorConfig,
        grid: OccupancyGrid,
        layer: ObstacleLayer,
        model: RobotModel,
        drive: DrivePredictor | None = None,
    ) -> None:
        super().__init__(config, grid, layer, model, drive)
        self.impedance = ImpedanceFilter(config.impedance)
        self.max_speed_mps = min(config.max_speed_mps, config.impedance_max_speed_mps)
        self._inside = False  # the controller applies the deflection itself

    def attach(self, controller: Controller) -> None:
        """Put the deflection on an XY PID's velocity output (eq. 52 on its U)."""
        self._inside = isinstance(controller, FiltersVelocity)
        if isinstance(controller, FiltersVelocity):
            controller.velocity_filter = self.impedance.inertial

    def observe(self, obs: Observation, sonar: SonarPoses) -> None:
        """Feed the deflection the echoes (those the map does not explain, by default)."""
        ranges = obs.sonar_ranges_m
        if self.config.impedance_unmapped and ranges:
            tol = self.config.costmap.explain_tol_m
            ranges = unexplained(ranges, self.mapped(obs, sonar)[0], tol)
        self.impedance.update(ranges)

    def clock_rate(self, view: ClockView) -> float:
        """The reference runs on past the obstacle, as in the thesis; it waits only once it
        leads the robot by ``impedance_lead_m`` of path."""
        return lead_rate(view, self.config.impedance_lead_m)

    def filter(
        self,
        cmd: DriveCommand,
        obs: Observation,
        ranges: Sequence[float],
        sonar: SonarPoses,
    ) -> tuple[DriveCommand, str]:
        """Deflect ``cmd`` (unless the controller did), face a target behind before backing
        toward it, and guard with the collision monitor (``impedance_guard``)."""
        if not ranges:
            return cmd, "clear"
        dev = self.impedance.current
        zone = "deflect" if dev.active else "clear"
        if dev.active and not self._inside:
            v, w = self.impedance.body(cmd.v_mps, cmd.omega_radps)
            cmd = DriveCommand(*saturate_body(v, w, self.model))
        u = self.impedance.last
        if cmd.v_mps < 0 and u is not None and not sees_behind(sonar):
            # the XY PID backs toward a target behind it; without rear sonars (and no
            # obstacle memory in this mode) it turns to face where it is told to go first
            cmd = face_first(u, obs.pose.theta)
        if not self.config.impedance_guard:
            return cmd, zone
        guarded, guard_zone = self.monitor(cmd, obs, ranges, sonar)
        return guarded, zone if guard_zone == "clear" else guard_zone


STRATEGIES: dict[str, type[_Base]] = {
    "costmap": CostmapAvoidance,
    "impedance": ImpedanceAvoidance,
    "none": NoAvoidance,
}


def make_avoidance(
    config: NavigatorConfig,
    grid: OccupancyGrid,
    layer: ObstacleLayer,
    model: RobotModel,
    drive: DrivePredictor | None = None,
) -> AvoidanceStrategy:
    """The strategy ``config.avoid`` names, over ``grid`` and ``layer`` (``drive``: the
    navigator's model of the drive, for the forward guard)."""
    return STRATEGIES[config.avoid](config, grid, layer, model, drive)
