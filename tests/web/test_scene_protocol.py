"""The scene over viser's wire protocol, against a running console with the simulated robot:
press buttons, click the ground, and see the goal, the path and the robot appear and move."""

from __future__ import annotations

import math
from collections.abc import Callable
from functools import partial
from typing import Any

import numpy as np
from fastapi.testclient import TestClient

from core.catalogue import (
    DEFAULT_CONTROLLER,
    DEFAULT_PLANNER,
    controller_names,
    planner_names,
)
from core.maps import load_map
from server.settings import Settings
from tests.web.conftest import TOKEN_SPEC, TOKENS, panels, scene_port, with_panel
from tests.web.viser_probe import ViserProbe

MAP = load_map(Settings().map_path)
GOAL = (4.6, 4.5)  # free space in the courtyard, north of the home station


def console_panel(console: TestClient) -> Any:
    """The one connected client's panel (to read what the server holds after its input)."""
    (panel,) = panels(console)
    return panel


def pick_goal(probe: ViserProbe, xy: tuple[float, float], toward: tuple[float, float]) -> None:
    probe.press("Pick goal on map")
    probe.click_ground(*xy)
    probe.wait_for(lambda: probe.gui[probe.find("goal x (m)")].get("value") == xy[0])
    probe.click_ground(*toward)
    heading = math.degrees(math.atan2(toward[1] - xy[1], toward[0] - xy[0]))
    probe.wait_for(
        lambda: probe.gui[probe.find("goal θ (°)")].get("value") == round(heading, 1),
        why="the heading",
    )
    probe.wait_for(lambda: not probe.click_enabled, why="the pick to end")


def test_map_lies_on_the_ground_at_its_place(
    make_console: Callable[..., TestClient], probes: Callable[..., ViserProbe]
) -> None:
    probe = probes(scene_port(make_console()))
    image = probe.wait_for(lambda: probe.nodes.get("/map"), why="the map image")
    x0, y0 = MAP.origin_xy
    assert image["render_width"] == MAP.width_m and image["render_height"] == MAP.height_m
    assert np.allclose(image["position"], (x0 + MAP.width_m / 2, y0 + MAP.height_m / 2, 0.0))
    assert image["_format"] == "png"
    label = probe.wait_for(lambda: probe.nodes.get("/stations/goal/label"))
    assert label["text"] == "goal"
    hx, hy, _ = MAP.stations["home"]
    assert np.allclose(probe.node("/stations/home")["position"], (hx, hy, 0.0))


def test_click_sets_goal_and_go_plans_and_drives(
    make_console: Callable[..., TestClient], probes: Callable[..., ViserProbe]
) -> None:
    console = make_console()
    probe = with_panel(probes, console)
    pick_goal(probe, GOAL, (GOAL[0] + 1.0, GOAL[1] + 1.0))  # facing north-east
    assert probe.value("goal y (m)") == GOAL[1]
    assert math.isclose(probe.value("goal θ (°)"), 45.0)
    marker = probe.wait_for(lambda: probe.nodes.get("/marker/goal", {}).get("visible"))
    assert marker and np.allclose(probe.node("/marker/goal")["position"][:2], GOAL)

    start = probe.wait_for(lambda: probe.nodes.get("/robot", {}).get("position"))
    probe.press("Go")
    runtime = console.app.state.runtime  # type: ignore[attr-defined]
    probe.wait_for(lambda: runtime.state().status == "moving", why="the mission to start")
    goal = runtime.state().goal
    assert (goal.x, goal.y) == GOAL and math.isclose(goal.theta, math.pi / 4, abs_tol=1e-3)

    path = probe.wait_for(
        lambda: (
            probe.nodes.get("/path", {}).get("visible")
            and probe.nodes["/path"]["points"] is not None
            and len(probe.nodes["/path"]["points"]) >= 12
        ),
        why="the planned path",
    )
    assert path
    pts = probe.node("/path")["points"].reshape(-1, 3)
    assert np.allclose(pts[-1, :2], GOAL, atol=0.05)  # the path ends at the goal
    assert probe.wait_for(lambda: probe.nodes.get("/marker/target", {}).get("visible"))

    def moved() -> bool:
        pos = probe.nodes["/robot"]["position"]
        return math.hypot(pos[0] - start[0], pos[1] - start[1]) > 0.3

    probe.wait_for(moved, why="the robot to move")
    assert any(k.startswith("/trail/") for k in probe.nodes)
    error_plot = next(v for v in probe.gui.values() if v.get("title") == "position error")
    probe.wait_for(lambda: len(error_plot["data"][0]) > 3, why="the error plot")
    assert any(n["title"].lower() == "planned" for n in probe.notifications)


def test_estop_reset_and_events_reach_every_client(
    make_console: Callable[..., TestClient], probes: Callable[..., ViserProbe]
) -> None:
    console = make_console()
    actor, watcher = with_panel(probes, console), with_panel(probes, console)
    runtime = console.app.state.runtime  # type: ignore[attr-defined]
    actor.press("E-STOP")
    actor.wait_for(lambda: runtime.estopped, why="the e-stop")
    for probe in (actor, watcher):  # notifications go to everyone, not just the one who acted
        probe.wait_note("Estop")
        # and each client's own status panel is updated with the live state
        probe.wait_for(partial(_says, probe, "EMERGENCY STOP"), why="the status to say so")
    actor.press("Mission", "Reset")
    actor.wait_for(lambda: not runtime.estopped, why="the reset")


def _says(probe: ViserProbe, text: str) -> bool:
    """Whether one of the client's markdown elements shows ``text``."""
    return any(text in str(g.get("_markdown")) for g in probe.gui.values())


def test_the_algorithm_dropdowns_are_the_catalogue_with_its_defaults_and_bounds(
    make_console: Callable[..., TestClient], probes: Callable[..., ViserProbe]
) -> None:
    probe = with_panel(probes, make_console())
    planner = probe.gui[probe.find("planner")]
    assert tuple(planner["options"]) == planner_names()
    assert planner["value"] == DEFAULT_PLANNER
    controller = probe.gui[probe.find("controller")]
    assert tuple(controller["options"]) == controller_names()
    assert controller["value"] == DEFAULT_CONTROLLER
    heading_bins = probe.gui[probe.find("heading_bins")]  # a Hybrid A* input, with its bounds
    assert (heading_bins["min"], heading_bins["max"]) == (8, 720)


def test_choosing_an_algorithm_shows_its_parameters(
    make_console: Callable[..., TestClient], probes: Callable[..., ViserProbe]
) -> None:
    console = make_console()
    probe = with_panel(probes, console)
    probe.find("turning_radius_m")  # hybrid A* is the default planner
    probe.set("planner", "astar")
    probe.find("connect")
    probe.wait_for(
        lambda: all(g.get("label") != "turning_radius_m" for g in probe.gui.values()),
        why="hybrid A*'s parameters to go",
    )
    probe.set("controller", "pid")
    assert probe.value("kp") == 0.64
    probe.set("kp", 0.9)
    panel = console_panel(console)
    probe.wait_for(lambda: panel._controller_box.values() == {"kp": 0.9}, why="kp to change")


def test_trajectory_form_runs_a_shape_and_draws_its_curve(
    make_console: Callable[..., TestClient], probes: Callable[..., ViserProbe]
) -> None:
    console = make_console()
    probe = with_panel(probes, console)
    probe.set("shape", "circle")
    probe.set("radius (m)", 0.5)
    probe.set("duration (s)", 20.0)
    panel = console_panel(console)
    probe.wait_for(lambda: panel.radius.value == 0.5 and panel.duration.value == 20.0)
    probe.press("Run trajectory")
    runtime = console.app.state.runtime  # type: ignore[attr-defined]
    probe.wait_for(lambda: runtime.state().mode == "trajectory", why="the trajectory")
    probe.wait_for(
        lambda: (
            probe.nodes.get("/reference_path", {}).get("visible")
            and len(probe.nodes["/reference_path"]["points"]) > 100
        ),
        why="the reference curve",
    )
    xy = probe.node("/reference_path")["points"].reshape(-1, 2, 3)[:, 0, :2]
    centre = xy.mean(axis=0)
    radii = np.hypot(*(xy - centre).T)
    assert np.allclose(radii, 0.5, atol=0.03)  # a circle of the radius asked for


def test_a_viewer_watches_and_an_operator_drives(
    make_console: Callable[..., TestClient], probes: Callable[..., ViserProbe]
) -> None:
    console = make_console(auth="tokens", tokens=TOKEN_SPEC)
    port = scene_port(console)
    runtime = console.app.state.runtime  # type: ignore[attr-defined]
    viewer = with_panel(probes, console, TOKENS["viewer"])
    viewer.find("Sign out")
    viewer.wait_for(lambda: viewer.nodes.get("/map"))
    # a read-only status: the only inputs are E-STOP and signing out
    assert viewer.labels(inputs_only=True) == {"E-STOP", "Sign out"}
    assert {"Plots", "Jobs"} <= viewer.labels()

    anonymous = probes(port)  # no token: signs in with the per-client box
    anonymous.set("Token", TOKENS["operator"])
    anonymous.press("Sign in")
    anonymous.wait_note("Signed in")
    anonymous.find("Run trajectory")
    # what one client types stays with it
    assert all(g.get("label") != "Token" or not g.get("value") for g in viewer.gui.values())
    anonymous.set("shape", "line")
    anonymous.press("Run trajectory")
    anonymous.wait_for(lambda: runtime.state().mode == "trajectory", why="the operator's run")
    anonymous.press("Sign out")
    anonymous.find("Sign in")
    anonymous.wait_for(lambda: "Run trajectory" not in anonymous.labels(), why="the controls to go")
    assert viewer.labels(inputs_only=True) == {"E-STOP", "Sign out"}


def test_map_upload_switches_the_map(
    make_console: Callable[..., TestClient], probes: Callable[..., ViserProbe]
) -> None:
    console = make_console()
    probe = with_panel(probes, console)
    first = dict(probe.wait_for(lambda: probe.nodes.get("/map")))
    content = (Settings().map_path.parent / "courtyard.map").read_bytes()
    probe.upload("Upload map (.map or image)", "yard-copy.map", content)
    probe.wait_for(
        lambda: any(n["title"] == "Map uploaded" for n in probe.notifications), why="the upload"
    )
    assert console.app.state.active_map == "yard-copy"  # type: ignore[attr-defined]
    grid = console.app.state.runtime.grid  # type: ignore[attr-defined]
    assert grid.shape != MAP.shape  # the .map rasterises to another grid than the PNG
    width = first["render_width"]
    probe.wait_for(
        lambda: probe.nodes["/map"]["render_width"] != width, why="the new map on the ground"
    )
    assert math.isclose(probe.node("/map")["render_width"], grid.width_m)
