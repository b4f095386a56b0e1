"""When a node counts as traversed: inside its deviation, and at a node where the vehicle stops,
only once the robot has settled (no broker, no runtime)."""

from __future__ import annotations

import math

from core.geometry import Pose
from core.messages import Observation
from server.vda5050.master import NodeSpec, action, order_message
from server.vda5050.messages import Headers
from server.vda5050.order import Order, parse_order
from server.vda5050.settings import Vda5050Settings
from server.vda5050.traversal import SETTLE_REPORTS, Settling, deviations, inside, stops_at

SETTINGS = Vda5050Settings(deviation_xy_m=0.15, deviation_theta_rad=math.radians(10.0))
STATIONS = {"home": (0.35, 3.05, 0.0)}


def order(nodes: list[NodeSpec]) -> Order:
    message = order_message(Headers("m", "v"), "o1", nodes, "courtyard")
    return parse_order(message, "courtyard", STATIONS)


def test_a_node_is_inside_its_deviation_on_position_and_heading() -> None:
    [_, node] = order([NodeSpec("a", 0.35, 3.05), NodeSpec("b", 3.0, 4.0, 1.0)]).nodes
    assert deviations(node, SETTINGS) == (0.15, math.radians(10.0))
    assert inside(Pose(3.1, 4.1, 1.0 + math.radians(9.9)), node, SETTINGS)
    assert not inside(Pose(3.0, 4.16, 1.0), node, SETTINGS)  # 0.16 m off
    assert not inside(Pose(3.0, 4.0, 1.0 - math.radians(10.1)), node, SETTINGS)
    assert inside(Pose(3.0, 4.0, 1.0 + math.pi), node, SETTINGS, position_only=True)


def test_the_vehicle_stops_at_the_decision_point_and_at_nodes_with_blocking_actions() -> None:
    nodes = [
        NodeSpec("a", 0.35, 3.05),
        NodeSpec("b", 1.0, 3.0),  # driven through
        NodeSpec("c", 2.0, 3.0, None, (action("pick", "HARD"),)),
        NodeSpec("d", 3.0, 3.0, None, (action("pick", "NONE"),)),  # may run while driving
        NodeSpec("e", 4.0, 3.0),  # the decision point (released up to here)
        NodeSpec("f", 5.0, 3.0),  # horizon
    ]
    message = order_message(Headers("m", "v"), "o1", nodes, "courtyard", released=5)
    message["edges"][3]["actions"] = [action("drop", "SOFT")]  # d -> e: must not drive meanwhile
    o = parse_order(message, "courtyard", STATIONS)
    assert [stops_at(o, i) for i in range(1, 5)] == [False, True, True, True]
    message["edges"][3]["actions"] = [action("drop", "NONE")]
    o = parse_order(message, "courtyard", STATIONS)
    assert [stops_at(o, i) for i in range(1, 5)] == [False, True, False, True]


def report(t_s: float, v_mps: float = 0.0, omega_radps: float = 0.0) -> Observation:
    return Observation(t_s, Pose(), v_mps, omega_radps)


def test_settling_needs_reports_in_a_row_at_rest_with_the_frame_unchanged() -> None:
    s, frame = Settling(), Pose(0.5, -0.2, 0.1)
    s.update(report(0.0, v_mps=0.3), frame)
    for k in range(1, SETTLE_REPORTS + 1):
        assert not s.settled
        s.update(report(0.1 * k), frame)
        s.update(report(0.1 * k), frame)  # the same report again: not counted twice
    assert s.settled and s.reports == SETTLE_REPORTS
    s.update(report(1.0), Pose(0.5, -0.2, 0.1 + math.radians(0.5)))  # the filter turned it
    assert s.reports == 0
    s.update(report(1.1, omega_radps=0.06), Pose(0.5, -0.2, 0.1 + math.radians(0.5)))
    assert s.reports == 0  # still turning
