"""Scene access over viser's wire protocol, with two and more real clients: each client has
its own GUI, built for its rights; an anonymous client changes nothing, not even with another
client's element ids; two operators' forms are independent; every value is checked again on
the server; an operator sets the robot's pose with two clicks."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from fastapi.testclient import TestClient

from core.catalogue import DEFAULT_PLANNER
from server.runtime import SetPose
from server.settings import Settings
from tests.web.conftest import (
    TOKEN_SPEC,
    TOKENS,
    count_requests,
    panels,
    scene_port,
    with_panel,
)
from tests.web.viser_probe import DISPLAY_ONLY, ViserProbe

GOAL = (4.6, 4.5)  # free space in the courtyard, north of the home station
#: What a driver's panel holds that a viewer's does not.
DRIVER_INPUTS = {"Go", "Mission", "Set pose", "Pick goal on map", "goal x (m)", "planner",
                 "avoidance", "controller", "Run trajectory", "Clear trail"}  # fmt: skip


def signed_in(probes: Callable[..., ViserProbe], console: TestClient, role: str) -> ViserProbe:
    """A client that connected with ``role``'s token, once its panel is built."""
    return with_panel(probes, console, TOKENS[role])


def inputs(probe: ViserProbe) -> dict[str, dict[str, Any]]:
    """What a client's screen shows of its inputs (uuid → the element's properties)."""
    with probe._cv:
        return {k: dict(v) for k, v in probe.gui.items() if v.get("type") not in DISPLAY_ONLY}


def form(panel: Any) -> dict[str, object]:
    """The values a driver's panel holds on the server."""
    return {
        "goal": (panel.goal_x.value, panel.goal_y.value, panel.goal_deg.value),
        "planner": panel.planner.value,
        "avoid": panel.avoid.value,
        "controller": panel.controller.value,
        "shape": panel.shape.value,
        "radius": panel.radius.value,
        "params": panel._planner_box.values(),
    }


def test_before_sign_in_a_client_sees_the_scene_and_a_sign_in_prompt_only(
    make_console: Callable[..., TestClient], probes: Callable[..., ViserProbe]
) -> None:
    console = make_console(auth="tokens", tokens=TOKEN_SPEC)
    anonymous = probes(scene_port(console))
    anonymous.find("Sign in")
    assert anonymous.wait_for(lambda: anonymous.nodes.get("/map"), why="the map")
    assert anonymous.wait_for(lambda: anonymous.nodes.get("/robot"), why="the robot")
    assert anonymous.labels() == {"Access", "Sign in", "Token"}  # a folder, a box, a button
    assert panels(console) == []


def test_an_anonymous_client_changes_nothing_even_with_an_operators_element_ids(
    make_console: Callable[..., TestClient], probes: Callable[..., ViserProbe]
) -> None:
    console = make_console(auth="tokens", tokens=TOKEN_SPEC)
    runtime = console.app.state.runtime  # type: ignore[attr-defined]
    operator = signed_in(probes, console, "operator")
    (panel,) = panels(console)
    anonymous = probes(scene_port(console))
    anonymous.find("Sign in")
    requests = count_requests(console)
    before = form(panel)
    seen_by_operator = inputs(operator)

    # the strongest attack: the operator's own element ids, as if they had leaked
    typed = {"goal x (m)": GOAL[0], "goal y (m)": GOAL[1], "planner": "astar",
             "avoidance": "none", "heading_bins": 9999.0, "shape": "line",
             "radius (m)": 19.0}  # fmt: skip
    for label, value in typed.items():
        anonymous.send_value(operator.find(label), value)
    for button in ("Go", "E-STOP", "Set pose", "Pick goal on map", "Run trajectory"):
        anonymous.send_value(operator.find(button), True)
    anonymous.send_value(operator.find("Mission"), "Stop")
    anonymous.click_ground(*GOAL, wait=False)
    anonymous.click_ground(GOAL[0] + 1, GOAL[1], wait=False)
    # a barrier: its messages are handled in order, so once this is answered all were
    anonymous.set("Token", "not-a-token")
    anonymous.press("Sign in")
    anonymous.wait_note("Sign-in failed")

    assert requests == []
    assert not runtime.estopped and runtime.state().status == "idle"
    assert form(panel) == before
    assert inputs(operator) == seen_by_operator  # the operator's screen did not change
    assert not any(t.startswith("Pick") for t in operator.titles())
    assert anonymous.labels() == {"Access", "Sign in", "Token"}

    # the same inputs from the operator do change its form (so the test can fail)
    operator.set("avoidance", "none")
    operator.wait_for(lambda: panel.avoid.value == "none", why="the operator's own change")


def test_two_operators_forms_are_independent(
    make_console: Callable[..., TestClient], probes: Callable[..., ViserProbe]
) -> None:
    console = make_console(auth="tokens", tokens=TOKEN_SPEC)
    first = signed_in(probes, console, "operator")
    second = signed_in(probes, console, "operator")
    mine, theirs = panels(console)
    untouched = form(theirs)
    seen_by_second = inputs(second)

    first.press("Pick goal on map")
    first.click_ground(*GOAL)
    first.click_ground(GOAL[0], GOAL[1] + 1.0)  # facing north
    first.wait_for(lambda: mine.goal_deg.value == 90.0, why="the first operator's pick")
    first.set("planner", "astar")
    first.set("connect", 3.0)
    first.set("avoidance", "impedance")
    first.wait_for(lambda: mine._planner_box.values() == {"connect": 3}, why="the parameter")
    assert first.wait_for(lambda: first.nodes.get("/marker/goal", {}).get("visible"))

    assert form(theirs) == untouched
    assert theirs.planner.value == DEFAULT_PLANNER and theirs.goal_x.value == 0.0
    assert inputs(second) == seen_by_second  # not one element of the second screen changed
    assert not second.nodes.get("/marker/goal", {}).get("visible")  # nor its scene

    second.set("planner", "rrt")
    second.wait_for(lambda: theirs.planner.value == "rrt", why="the second operator's choice")
    assert mine.planner.value == "astar"


def test_a_viewer_may_estop_and_an_operator_gets_no_map_upload(
    make_console: Callable[..., TestClient], probes: Callable[..., ViserProbe]
) -> None:
    console = make_console(auth="tokens", tokens=TOKEN_SPEC)
    runtime = console.app.state.runtime  # type: ignore[attr-defined]
    scene = console.app.state.scene  # type: ignore[attr-defined]
    admin = signed_in(probes, console, "admin")
    operator = signed_in(probes, console, "operator")
    viewer = signed_in(probes, console, "viewer")
    assert "Upload map (.map or image)" in admin.labels()
    assert DRIVER_INPUTS <= operator.labels(inputs_only=True)
    assert "Upload map (.map or image)" not in operator.labels()
    assert not DRIVER_INPUTS & viewer.labels()

    # an upload aimed at the admin's button is dropped before a byte is buffered
    content = (Settings().map_path.parent / "courtyard.map").read_bytes()
    operator.upload_to(admin.find("Upload map (.map or image)"), "evil.map", content)
    operator.press("Pick goal on map")  # a barrier: handled after the upload messages
    operator.wait_note("Pick the goal")
    buffered = [scene.server.gui._current_file_upload_states] + [
        c.gui._current_file_upload_states for c in scene.server.get_clients().values()
    ]
    assert all(states == {} for states in buffered)
    assert console.app.state.active_map != "evil"  # type: ignore[attr-defined]

    viewer.press("E-STOP")
    viewer.wait_for(lambda: runtime.estopped, why="the viewer's e-stop")


def test_inputs_are_checked_again_on_the_server(
    make_console: Callable[..., TestClient], probes: Callable[..., ViserProbe]
) -> None:
    console = make_console(auth="tokens", tokens=TOKEN_SPEC)
    operator = signed_in(probes, console, "operator")
    (panel,) = panels(console)
    requests = count_requests(console)

    def refused(press: str, title: str, says: str, option: str | None = None) -> None:
        count = operator.titles().count(title)
        operator.press(press, option)
        note = operator.wait_for(
            lambda: [n for n in operator.notifications if n["title"] == title][count:],
            why=f"{title} for {says!r}",
        )[0]
        assert says in note["body"]

    operator.set("goal x (m)", 1000.0)
    operator.set("goal y (m)", GOAL[1])
    refused("Go", "Go refused", "goal (1000.00, 4.50) m lies outside the map")
    operator.set("goal x (m)", math.nan)
    refused("Go", "Go refused", "goal x (m) must be a finite number")
    operator.set("goal x (m)", GOAL[0])
    operator.set("heading_bins", 99999.0)  # viser does not enforce an input's max
    refused("Go", "Go refused", "heading_bins must be ≥ 8 and ≤ 720")
    operator.set("radius (m)", 50.0)
    refused("Run trajectory", "Trajectory refused", "radius (m) must be ≥ 0.1 and ≤ 20; got 50")
    operator.set("planner", "no-such-planner")  # not one of the dropdown's options
    note = operator.wait_note("planner refused")
    assert "'no-such-planner' is not one of" in note["body"]
    operator.wait_for(lambda: panel.planner.value == DEFAULT_PLANNER, why="the default back")
    assert requests == []


def test_an_operator_sets_the_pose_with_two_clicks(
    make_console: Callable[..., TestClient], probes: Callable[..., ViserProbe]
) -> None:
    console = make_console(auth="tokens", tokens=TOKEN_SPEC)
    runtime = console.app.state.runtime  # type: ignore[attr-defined]
    operator = signed_in(probes, console, "operator")
    watcher = signed_in(probes, console, "operator")
    before = runtime.localization().pose
    assert math.dist((before.x, before.y), GOAL) > 1.0  # the pose set is somewhere else
    requests = count_requests(console)

    operator.press("Set pose")
    operator.click_ground(*GOAL)
    marker = operator.wait_for(
        lambda: (
            operator.nodes.get("/marker/pose", {}).get("visible")
            and operator.nodes["/marker/pose"].get("position")
        ),
        why="the pose marker after the first click",
    )
    assert math.dist(marker[:2], GOAL) < 1e-6
    operator.click_ground(GOAL[0] - 1.0, GOAL[1])  # facing west
    note = operator.wait_note("Pose set")
    estimate = runtime.localization()
    assert math.dist((estimate.pose.x, estimate.pose.y), GOAL) < 0.1
    assert abs(math.remainder(estimate.pose.theta - math.pi, 2 * math.pi)) < math.radians(5)
    assert f"({GOAL[0]:.1f}" in note["body"]
    (request,) = requests
    assert isinstance(request, SetPose) and request.spread is not None
    assert (request.pose.x, request.pose.y) == GOAL
    assert request.spread.xy_m == 0.25 and math.isclose(request.spread.theta_rad, math.radians(15))
    assert not watcher.nodes.get("/marker/pose", {}).get("visible")  # picked for one client


def test_a_viewer_gets_no_set_pose_tool(
    make_console: Callable[..., TestClient], probes: Callable[..., ViserProbe]
) -> None:
    console = make_console(auth="tokens", tokens=TOKEN_SPEC)
    viewer = signed_in(probes, console, "viewer")
    assert "Set pose" not in viewer.labels()
    assert not viewer.click_enabled
