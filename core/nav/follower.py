"""The path follower: the reference being tracked, its governed clock, and each cycle's command.

What Nav2's controller server is to its navigator: it holds the reference (a timed path or an
anchored formula trajectory), runs its clock at the rate the avoidance strategy and the
junction of a replan in flight allow (:mod:`core.nav.clock`), asks the controller for a
command against the reference replayed at that rate, keeps it to the mission's speed and has
the strategy make it safe.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from core.avoidance.approach import ApproachWatch
from core.avoidance.monitor import SpeedLimits
from core.avoidance.pathcheck import PathTracker
from core.control.base import Controller
from core.messages import DriveCommand, Observation, WheelCommand
from core.nav.avoidance import AvoidanceStrategy
from core.nav.clock import ClockView, junction_rate
from core.robot import RobotModel, wheels_to_body
from core.trajectory import Reference, ReferenceSample
from core.trajectory.anchored import RetimedReference
from core.trajectory.path import time_parameterize

#: Commands on a planned path keep within this factor of the mission's speed cap.
CATCH_UP = 1.25


class PathFollower:
    """Tracks one reference at a time (see the module docstring).

    Args:
        planning_model: the limits references are timed under.
        speed_limits: the collision monitor's model (for the approach watch).
    """

    def __init__(self, planning_model: RobotModel, speed_limits: SpeedLimits) -> None:
        self.planning_model = planning_model
        self.reference: Reference | None = None
        self.path: NDArray[np.float64] | None = None
        self.tracker: PathTracker | None = None
        self.ref_t = 0.0
        self.ended_t: float | None = None  # robot time the reference ended
        self.stop_since: float | None = None  # robot time the robot was first held at a stop
        self.sample: ReferenceSample | None = None
        self.error_m = 0.0
        self._approach = ApproachWatch(speed_limits)
        self._cap_mps = math.inf  # the speed cap being ramped (see _ramp_cap)
        self._cap_t_s: float | None = None

    def drive_along(self, poses: NDArray[np.float64], **timing: Any) -> None:
        """Follow ``poses`` from now on, timed under the planning limits with ``timing``
        (:func:`core.trajectory.path.time_parameterize`'s keywords)."""
        self.path = poses
        self.reference = time_parameterize(poses, self.planning_model, **timing)
        self.tracker = PathTracker(self.reference.points)
        self.ref_t, self.ended_t, self.stop_since = 0.0, None, None

    def command(
        self,
        obs: Observation,
        sonar: Sequence[tuple[float, float, float]],
        controller: Controller,
        avoidance: AvoidanceStrategy,
        planned: bool,
        junction_t_s: float | None,
        speed_cap_mps: float = math.inf,
    ) -> tuple[DriveCommand, str, float]:
        """This cycle's command, the zone it leaves the robot in, and the clock's rate.

        Args:
            planned: the reference is a planned path (its clock is governed; a formula
                trajectory keeps real time).
            junction_t_s: reference time of a deferred replan's junction, where the clock
                comes to a stop (``None``: no replan in flight).
            speed_cap_mps: a speed the robot is brought under (e.g. on a doubtful pose), at
                the planning deceleration from its speed now (a cap that dropped at once
                would leave the robot ahead of its reference, which then backs it up); a
                planned reference is replayed slower to match.
        """
        cap = self._ramp_cap(speed_cap_mps, obs, avoidance.max_speed_mps)
        assert self.reference is not None
        sample = self.reference.sample(self.ref_t)
        self.sample = sample
        view = ClockView.of(self.reference, self.tracker, self.ref_t, sample, obs.pose)
        self.error_m = view.error_m
        rate, blocked_ahead = 1.0, False
        if planned:
            rate = avoidance.clock_rate(view)
            if junction_t_s is not None:
                rate = min(rate, junction_rate(self.ref_t, junction_t_s))
            if abs(sample.v_mps) > cap:
                rate = min(rate, cap / abs(sample.v_mps))
        mapped = avoidance.mapped(obs, sonar)[0] if obs.sonar_ranges_m else None
        ranges = self._approach.update(
            obs.t_s, obs.sonar_ranges_m, sonar, obs.v_mps, obs.omega_radps, mapped
        )
        if planned:
            factor, blocked_ahead = avoidance.reference_rate(sample, obs, ranges, sonar)
            rate *= factor
        ref = self.reference if rate == 1.0 else RetimedReference(self.reference, self.ref_t, rate)
        cmd = self._as_drive(controller.command(self.ref_t, obs, ref))
        cap_mps = CATCH_UP * avoidance.max_speed_mps if planned else math.inf
        cmd = self._cap_speed(cmd, min(cap_mps, cap))
        cmd, zone = avoidance.filter(cmd, obs, ranges, sonar)
        if blocked_ahead or zone == "stop":
            self.stop_since = obs.t_s if self.stop_since is None else self.stop_since
        else:
            self.stop_since = None
        return cmd, zone, rate

    def advance(self, dt_s: float, now_s: float) -> None:
        """Run the reference clock on by ``dt_s``; note when the reference ends."""
        assert self.reference is not None
        self.ref_t += dt_s
        if self.ref_t >= self.reference.duration_s and self.ended_t is None:
            self.ended_t = now_s

    def _ramp_cap(self, target_mps: float, obs: Observation, top_mps: float) -> float:
        """The speed cap of this cycle: down toward ``target_mps`` from the robot's speed when
        it comes, back up when it goes (``inf`` once above ``top_mps``, the mission's speed),
        both at the planning acceleration."""
        cap, a = self._cap_mps, self.planning_model.accel_mps2
        dt = 0.0 if self._cap_t_s is None else max(0.0, obs.t_s - self._cap_t_s)
        self._cap_t_s = obs.t_s
        if math.isinf(cap) and math.isinf(target_mps):
            return cap
        if math.isinf(cap):
            cap = max(target_mps, abs(obs.v_mps))
        cap = max(target_mps, cap - a * dt) if target_mps <= cap else cap + a * dt
        self._cap_mps = math.inf if math.isinf(target_mps) and cap >= top_mps else cap
        return cap

    def _as_drive(self, cmd: DriveCommand | WheelCommand) -> DriveCommand:
        if isinstance(cmd, WheelCommand):
            track = self.planning_model.track_m
            return DriveCommand(*wheels_to_body(cmd.left_mps, cmd.right_mps, track))
        return cmd

    @staticmethod
    def _cap_speed(cmd: DriveCommand, cap_mps: float) -> DriveCommand:
        """The robot, not only its reference, keeps to the mission's speed (with a margin to
        catch up): a PID far from its reference would otherwise ask for the robot's top speed."""
        if abs(cmd.v_mps) <= cap_mps:
            return cmd
        k = cap_mps / abs(cmd.v_mps)
        return DriveCommand(cmd.v_mps * k, cmd.omega_radps * k)
