"""When a node counts as traversed (VDA 5050 2.1: the vehicle decides, once it is inside the
node's ``allowedDeviationXY`` and ``allowedDeviationTheta``), judged on the localized pose.

A node the vehicle drives through counts as soon as the localized pose is inside its
deviation. A node where the vehicle stops (the last node of the base, the decision point, or
a node with a ``SOFT`` or ``HARD`` action, or before an edge with one: the vehicle must not
drive while those run, and an edge's actions start as it leaves the node) counts
only once the robot has settled there: its leg over, the robot at rest and the localization's
map → odom frame unchanged over :data:`SETTLE_REPORTS` reports in a row. A moving robot's
estimate lags the truth (the report's latency, the wheels' lag, the turn still decelerating)
and the filter may still be pulling the frame toward its mean: in the 100-order warehouse run
(``bench/vda5050_orders.py``) 8 of 200 nodes marked so had the true pose outside the deviation
(up to 0.20 m and 25°).
"""

from __future__ import annotations

import math

from core.geometry import Pose, angle_diff
from core.messages import Observation
from core.nav.arrival import frame_still
from core.nav.checkers import ARRIVED_SPEED_MPS, TURNING_RADPS
from server.vda5050.order import Node, Order
from server.vda5050.settings import Vda5050Settings

#: Reports in a row (10 Hz) a robot must stand still, its localization frame at rest, before a
#: node where it stops counts as traversed: the first still report may be one cycle old
#: (latency), the second sees the wheels' lag run out, the third that nothing moved since.
SETTLE_REPORTS = 3


def deviations(node: Node, settings: Vda5050Settings) -> tuple[float, float]:
    """The node's allowed deviations (m, rad), the settings' defaults where it gives none; a
    heading deviation of 0 (or a node without ``theta``) leaves the heading free."""
    p = node.position
    assert p is not None
    xy_m = p.deviation_xy_m if p.deviation_xy_m is not None else settings.deviation_xy_m
    th_rad = p.deviation_theta_rad
    return xy_m, abs(th_rad if th_rad is not None else settings.deviation_theta_rad)


def inside(pose: Pose, node: Node, settings: Vda5050Settings, position_only: bool = False) -> bool:
    """Whether ``pose`` (map frame) is inside ``node``'s allowed deviation.

    Args:
        pose: the pose to judge (the localized one).
        node: a node with a position.
        settings: the default deviations.
        position_only: judge the position alone (the first node of an order).
    """
    p = node.position
    assert p is not None
    xy_m, th_rad = deviations(node, settings)
    if math.hypot(pose.x - p.x_m, pose.y - p.y_m) > xy_m:
        return False
    if position_only or p.theta_rad is None or th_rad == 0.0:
        return True
    return abs(angle_diff(pose.theta, p.theta_rad)) <= th_rad


def stops_at(order: Order, index: int) -> bool:
    """Whether the vehicle stops at node ``index`` of ``order``: the decision point, or a node
    with (or before an edge with) an action during which the vehicle must not drive."""
    if index >= order.base_end:
        return True
    actions = order.nodes[index].actions + order.edges[index].actions
    return any(a.blocking_type != "NONE" for a in actions)


class Settling:
    """Counts the robot's reports in a row at rest with the localization frame unchanged."""

    def __init__(self) -> None:
        self.reports = 0
        self._frame: Pose | None = None
        self._t_s = -math.inf

    @property
    def settled(self) -> bool:
        """At rest for :data:`SETTLE_REPORTS` reports."""
        return self.reports >= SETTLE_REPORTS

    def update(self, obs: Observation | None, frame: Pose) -> None:
        """Take the newest report and the localization's ``map_from_odom`` frame (a report
        already seen is not counted twice)."""
        if obs is None or obs.t_s <= self._t_s:
            return
        at_rest = abs(obs.v_mps) < ARRIVED_SPEED_MPS and abs(obs.omega_radps) < TURNING_RADPS
        unchanged = self._frame is not None and frame_still(self._frame, frame)
        self.reports = self.reports + 1 if at_rest and unchanged else 0
        self._frame, self._t_s = frame, obs.t_s
