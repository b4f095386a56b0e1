"""A node counts as traversed on the localized pose (VDA 5050), but the robot must really be
there: judged on the simulator's true pose when the vehicle reports the node, and where the
robot comes to rest."""

from __future__ import annotations

import asyncio
import math

from core.geometry import Pose, angle_diff
from core.nav.checkers import ARRIVED_SPEED_MPS, TURNING_RADPS
from core.nav.guards import REACTION_S
from server.vda5050.master import NodeSpec, action, order_message
from server.vda5050.order import Node
from tests.server.vda5050.conftest import Rig, true_pose

MAP = "courtyard"
HOME = NodeSpec("home", 0.35, 3.05)
#: Reached after 2.5 m along the courtyard's x axis, facing a quarter turn away from the way in
#: (the navigator turns on the spot there), with a tight heading deviation.
TURN_AT = (2.85, 3.05, math.pi / 2)
DEVIATION_THETA_RAD = math.radians(4.0)
DEVIATION_XY_M = 0.15


async def test_a_node_with_a_heading_is_traversed_only_with_the_true_heading_inside(
    rig: Rig,
) -> None:
    m, runtime = rig.master, rig.runtime
    marked: list[tuple[str, Pose]] = []  # each node as it is marked, with the true pose then

    def on_traverse(node: Node) -> None:
        marked.append((node.node_id, true_pose(runtime)))

    rig.bridge.vehicle.on_traverse = on_traverse
    x, y, theta = TURN_AT
    goal = NodeSpec("turn", x, y, theta, (action("drop", "HARD", loadId="bin"),))
    message = order_message(m.headers, "o-turn", [HOME, goal], MAP)
    position = message["nodes"][1]["nodePosition"]
    position["allowedDeviationTheta"] = DEVIATION_THETA_RAD
    position["allowedDeviationXY"] = DEVIATION_XY_M
    await m.send_order(message)
    await m.wait_for("state", lambda s: s["lastNodeId"] == "turn", 30.0)
    at_report = true_pose(runtime)
    await asyncio.sleep(0.5)  # 15 robot seconds at the suite's 30x: at rest under the drop
    at_rest = true_pose(runtime)
    assert [name for name, _ in marked] == ["home", "turn"]
    when_marked = marked[1][1]
    for pose in (when_marked, at_report, at_rest):
        off_deg = abs(math.degrees(angle_diff(pose.theta, theta)))
        assert off_deg <= math.degrees(DEVIATION_THETA_RAD), (when_marked, at_report, at_rest)
        assert math.hypot(pose.x - x, pose.y - y) <= DEVIATION_XY_M
    # marked where it stands: after the node was reported the robot moved on at most what "at
    # rest" allows through the drive's reaction time (7 mm, 1.0 deg); marked while it still
    # turned, the robot went on 3.5-4.5 deg
    moved_m = math.hypot(at_rest.x - when_marked.x, at_rest.y - when_marked.y)
    turned_rad = abs(angle_diff(at_rest.theta, when_marked.theta))
    assert moved_m <= ARRIVED_SPEED_MPS * REACTION_S, moved_m
    assert turned_rad <= TURNING_RADPS * REACTION_S, math.degrees(turned_rad)
