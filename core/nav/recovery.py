"""The navigator's memory of where the robot has been, and the stitching of replanned paths.

A robot pinned by an obstacle (the collision monitor holds it, or a plan cannot start where it
stands) backs off along its own trail, which its footprint swept a moment ago; a replan made
while moving is spliced onto the stretch of the current path up to its junction.

The trail is kept in the odometric frame, which is continuous, and placed on the map with the
frame of the moment it is used: recorded in the map frame it jumped wherever the localized
pose jumped (a relocalization 0.6 m along an aisle), and backing "along" it then drove the
robot, blind behind, across ground it had never swept (missions 707 and 831 of
``carga bench missions`` touched unmapped boxes so, at 0.14 m/s).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from core.geometry import Pose
from core.planning.base import poses_from_points

#: Trail of recent poses kept for backing off: a point every this many metres ...
TRAIL_STEP_M = 0.02
#: ... and at most this many points.
TRAIL_POINTS = 100


class Trail:
    """Recent odometric poses of the robot, oldest first."""

    def __init__(self) -> None:
        self.poses: list[tuple[float, float, float]] = []

    def record(self, pose: Pose) -> None:
        """Remember the odometric pose if the robot has moved since the last one."""
        trail = self.poses
        if not trail or math.dist(trail[-1][:2], (pose.x, pose.y)) >= TRAIL_STEP_M:
            trail.append((pose.x, pose.y, pose.theta))
            if len(trail) > TRAIL_POINTS:
                del trail[: len(trail) - TRAIL_POINTS]

    def covers(self, points: NDArray[np.float64], tolerance_m: float) -> bool:
        """Whether every (x, y) of ``points`` lies within ``tolerance_m`` of a recorded pose."""
        if not self.poses:
            return False
        trail = np.asarray(self.poses, dtype=np.float64)[:, :2]
        d2 = ((points[:, None, :2] - trail[None, :, :]) ** 2).sum(axis=2)
        return bool((d2.min(axis=1) <= tolerance_m * tolerance_m).all())

    def back_off(
        self, pose: Pose, distance_m: float, map_from_odom: Pose | None = None
    ) -> tuple[NDArray[np.float64], float] | None:
        """Map poses from ``pose`` back along the trail (placed on the map by
        ``map_from_odom``; ``None``: the identity) for about ``distance_m``, with the headings
        the robot had there (so a reference through them is driven in reverse), and the
        distance; ``None`` if the trail is too short. The stretch backed over is forgotten."""
        frame = map_from_odom or Pose(0.0, 0.0, 0.0)
        pts, dist, keep = [(pose.x, pose.y, pose.theta)], 0.0, len(self.poses)
        for k in range(len(self.poses) - 1, -1, -1):
            q = frame.compose(Pose(*self.poses[k]))
            p = (q.x, q.y, q.theta)
            dist += math.dist(pts[-1][:2], p[:2])
            pts.append(p)
            keep = k
            if dist >= distance_m:
                break
        if dist < 0.5 * distance_m or math.dist((pose.x, pose.y), pts[-1][:2]) < 0.05:
            return None
        del self.poses[keep:]
        return np.array(pts), dist


def splice(
    points: NDArray[np.float64], first: int, junction: int, plan: NDArray[np.float64]
) -> NDArray[np.float64]:
    """The current path's ``points[first:junction]`` (headings along it) followed by ``plan``,
    which starts at ``points[junction]``."""
    prefix = np.asarray(points[first:junction, :2], dtype=np.float64)
    plan = np.asarray(plan, dtype=np.float64)
    if len(prefix) == 0:
        return plan.copy()
    joined = poses_from_points(np.vstack([prefix, plan[:1, :2]]), 0.0)
    joined[-1, 2] = plan[0, 2]
    return np.vstack([joined, plan[1:]])
