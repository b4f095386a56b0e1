"""One client's control panel, in its own GUI (``client.gui``): what one user types, picks or
presses never changes another's screen.

What a client gets follows its rights: everyone signed in sees the live status, the plots,
the jobs table and E-STOP; a driver (operator, admin) gets the mission buttons, goal picking,
the "Set pose" tool, the algorithm choice with its parameters and the trajectory form; the
``maps`` right adds the map upload. Every value is checked again here before use (viser
applies what a client sends and enforces no bounds): numbers against their inputs' bounds,
choices against the catalogue, poses against the map.

Callbacks run on viser's worker threads; each hands a request to the console through the
:class:`SceneActions` callables (which block until the console answered) and shows a
refusal to the client that acted.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, get_args

import viser

from core.catalogue import CONTROLLERS, DEFAULT_CONTROLLER, DEFAULT_PLANNER, PLANNERS
from core.geometry import Pose
from core.localization.base import PoseEstimate
from core.maps.grid import OccupancyGrid
from core.nav.navigator import Avoidance
from core.planning.base import check_pose_on_map
from core.requests import GoalRequest, TrajectoryRequest
from core.trajectory import SHAPES
from web.access import Access
from web.inputs import ParamBox, checked_choice, checked_number, pose_of
from web.live import LiveState, LiveView
from web.params import controller_params, planner_params
from web.picking import ClientMarkers, pick_pose

AVOIDANCE: tuple[str, ...] = get_args(Avoidance)


@dataclass(frozen=True)
class SceneActions:
    """What the scene may ask of the console.

    Each call blocks until the console has answered (viser runs callbacks in worker threads)
    and raises an exception whose message tells the operator what to change.

    Args:
        go: start a goal mission.
        follow: start a formula trajectory.
        cancel: end the mission.
        stop: stop the robot and the mission.
        estop: emergency stop.
        reset: clear an emergency stop.
        upload_map: keep an uploaded map file and make it active; returns a message.
        set_pose: tell the localizer where the robot stands; returns its estimate after.
    """

    go: Callable[[GoalRequest], object]
    follow: Callable[[TrajectoryRequest], object]
    cancel: Callable[[], object]
    stop: Callable[[], object]
    estop: Callable[[], object]
    reset: Callable[[], object]
    upload_map: Callable[[str, bytes], str] | None = None
    set_pose: Callable[[Pose], PoseEstimate] | None = None


@dataclass(frozen=True)
class PanelContext:
    """What every client's panel shares.

    Args:
        actions: the console's callables.
        access: who may do what.
        live: the live state the panels show.
        grid: the map shown now (goals and poses must lie on it).
        clear_trail: forget the travelled trail.
    """

    actions: SceneActions
    access: Access
    live: LiveState
    grid: Callable[[], OccupancyGrid]
    clear_trail: Callable[[], None]


class ClientPanel:
    """The GUI of one client, built for its rights; :meth:`remove` takes it down."""

    def __init__(self, client: viser.ClientHandle, ctx: PanelContext) -> None:
        self.client = client
        self.ctx = ctx
        rights = ctx.access.rights(client.client_id)
        gui = client.gui
        self.view = LiveView(gui, ctx.live)
        self._handles: list[Any] = [self.view.add_status()]
        self._handles.append(self.view.add_vda5050())
        self.markers: ClientMarkers | None = None
        if "drive" in rights:
            self._add_mission(gui)
        if rights:
            self.estop = gui.add_button("E-STOP", color="red", icon=viser.Icon.HAND_STOP)
            self.estop.on_click(self._on_estop)
            self._handles.append(self.estop)
        if "drive" in rights:
            self.markers = ClientMarkers(client.scene)
            self._add_goal(gui)
            self._add_algorithms(gui)
            self._add_trajectory(gui)
        self._handles += [self.view.add_plots(), self.view.add_jobs()]
        if "drive" in rights or "maps" in rights:
            self._add_map(gui, rights)

    def remove(self) -> None:
        """Take this panel out of the client's GUI and scene (its rights changed)."""
        self.client.scene.remove_click_callback("all")
        for handle in self._handles:
            handle.remove()
        self._handles = []
        if self.markers is not None:
            self.markers.remove()

    # -- building -------------------------------------------------------------------------

    def _add_mission(self, gui: viser.GuiApi) -> None:
        self.go = gui.add_button("Go", color="green", icon=viser.Icon.PLAYER_PLAY)
        self.controls = gui.add_button_group("Mission", ("Cancel", "Stop", "Reset"))
        self.go.on_click(self._on_go)
        self.controls.on_click(self._on_control)
        self._handles += [self.go, self.controls]

    def _add_goal(self, gui: viser.GuiApi) -> None:
        self.set_pose = gui.add_button("Set pose", icon=viser.Icon.CURRENT_LOCATION)
        self.set_pose.on_click(self._on_set_pose)
        with gui.add_folder("Goal") as folder:
            self.pick_goal = gui.add_button("Pick goal on map", icon=viser.Icon.MAP_PIN)
            self.goal_x = gui.add_number("goal x (m)", 0.0, step=0.01)
            self.goal_y = gui.add_number("goal y (m)", 0.0, step=0.01)
            self.goal_deg = gui.add_number("goal θ (°)", 0.0, min=-360.0, max=360.0, step=1.0)
            self.from_robot = gui.add_checkbox("start at the robot", True)
            self.pick_start = gui.add_button("Pick start on map")
            self.start_x = gui.add_number("start x (m)", 0.0, step=0.01, visible=False)
            self.start_y = gui.add_number("start y (m)", 0.0, step=0.01, visible=False)
            self.start_deg = gui.add_number(
                "start θ (°)", 0.0, min=-360.0, max=360.0, step=1.0, visible=False
            )
        self._handles += [self.set_pose, folder]
        self.pick_goal.on_click(lambda e: self._pick(e, "goal"))
        self.pick_start.on_click(lambda e: self._pick(e, "start"))
        for h in (self.goal_x, self.goal_y, self.goal_deg, self.start_x, self.start_y,
                  self.start_deg, self.from_robot):  # fmt: skip
            h.on_update(lambda _: self._refresh_markers())
        self._goal_picked = False

    def _add_algorithms(self, gui: viser.GuiApi) -> None:
        with gui.add_folder("Planner", expand_by_default=False) as planner_folder:
            self.planner = gui.add_dropdown(
                "planner", tuple(PLANNERS), initial_value=DEFAULT_PLANNER
            )
            self.avoid = gui.add_dropdown("avoidance", AVOIDANCE, initial_value="costmap")
            self._planner_box = ParamBox(gui, planner_folder)
        with gui.add_folder("Controller", expand_by_default=False) as controller_folder:
            self.controller = gui.add_dropdown(
                "controller", tuple(CONTROLLERS), initial_value=DEFAULT_CONTROLLER
            )
            self._controller_box = ParamBox(gui, controller_folder)
        self._handles += [planner_folder, controller_folder]
        self._show_planner_params()
        self._show_controller_params()
        self.planner.on_update(lambda _: self._show_planner_params())
        self.controller.on_update(lambda _: self._show_controller_params())

    def _add_trajectory(self, gui: viser.GuiApi) -> None:
        with gui.add_folder("Trajectory", expand_by_default=False) as folder:
            self.shape = gui.add_dropdown("shape", SHAPES, initial_value="circle")
            self.radius = gui.add_number("radius (m)", 1.0, min=0.1, max=20.0, step=0.05)
            self.duration = gui.add_number("duration (s)", 40.0, min=1.0, max=3600.0, step=1.0)
            self.run_shape = gui.add_button("Run trajectory", icon=viser.Icon.ROUTE)
        self.run_shape.on_click(self._on_trajectory)
        self._handles.append(folder)

    def _add_map(self, gui: viser.GuiApi, rights: frozenset[str]) -> None:
        with gui.add_folder("Map", expand_by_default=False) as folder:
            if "maps" in rights:
                self.upload = gui.add_upload_button(
                    "Upload map (.map or image)", icon=viser.Icon.UPLOAD, mime_type="*/*"
                )
                self.upload.on_upload(self._on_upload)
            if "drive" in rights:
                clear = gui.add_button("Clear trail")
                clear.on_click(lambda e: self._if_may(e, "drive", self.ctx.clear_trail))
        self._handles.append(folder)

    def _show_planner_params(self) -> None:
        name = self._known(self.planner, tuple(PLANNERS), DEFAULT_PLANNER)
        self._planner_box.show(PLANNERS[name].params, planner_params(name))

    def _show_controller_params(self) -> None:
        name = self._known(self.controller, tuple(CONTROLLERS), DEFAULT_CONTROLLER)
        self._controller_box.show(CONTROLLERS[name].params, controller_params(name))

    def _known(
        self, dropdown: viser.GuiDropdownHandle[str], names: tuple[str, ...], default: str
    ) -> str:
        """The dropdown's choice; a name not in the catalogue (a client can send anything)
        is replaced by the default, and the client is told."""
        name = dropdown.value
        if name in names:
            return name
        self._refuse(dropdown.label, f"{name!r} is not one of {', '.join(names)}; using {default}")
        dropdown.value = default  # type: ignore[misc]  # runs the update callback again
        return default

    # -- requests -----------------------------------------------------------------------

    def _ask(self, what: str, call: Callable[[], object]) -> object | None:
        """Run ``call``; a refusal (its message says what to change) is shown to the client."""
        try:
            return call() or True
        except Exception as err:
            self.client.add_notification(
                f"{what} refused", str(err), color="red", auto_close_seconds=8.0
            )
            return None

    def _refuse(self, what: str, why: str) -> None:
        self.client.add_notification(f"{what} refused", why, color="yellow", auto_close_seconds=6.0)

    def _if_may(self, event: viser.GuiEvent, right: str, call: Callable[[], object]) -> None:
        if self.ctx.access.may(event.client, right):
            call()

    def goal_request(self) -> GoalRequest:
        """The goal mission the panel's fields describe, every value checked (raises a
        CargaError that names the value and what it must be)."""
        grid = self.ctx.grid()
        goal = pose_of(self.goal_x, self.goal_y, self.goal_deg, "goal")
        check_pose_on_map(grid, goal, "goal")
        start = None
        if not self.from_robot.value:
            start = pose_of(self.start_x, self.start_y, self.start_deg, "start")
            check_pose_on_map(grid, start, "start")
        planner = checked_choice(self.planner.value, tuple(PLANNERS), "planner")
        controller = checked_choice(self.controller.value, tuple(CONTROLLERS), "controller")
        return GoalRequest(
            goal=goal,
            start=start,
            planner=planner,
            controller=controller,
            avoid=checked_choice(self.avoid.value, AVOIDANCE, "avoidance"),  # type: ignore[arg-type]
            planner_options=self._planner_box.values(),
            controller_params=self._controller_box.values(),
        )

    def trajectory_request(self) -> TrajectoryRequest:
        """The trajectory the form describes, every value checked."""
        return TrajectoryRequest(
            shape=checked_choice(self.shape.value, SHAPES, "shape"),
            radius_m=checked_number(self.radius, "radius (m)"),
            duration_s=checked_number(self.duration, "duration (s)"),
            controller=checked_choice(self.controller.value, tuple(CONTROLLERS), "controller"),
            controller_params=self._controller_box.values(),
        )

    def _on_go(self, event: viser.GuiEvent) -> None:
        if not self.ctx.access.may(event.client, "drive"):
            return
        if not self._goal_picked:
            self._refuse("Go", "pick a goal on the map (or type it) first")
            return
        self._ask("Go", lambda: self.ctx.actions.go(self.goal_request()))

    def _on_trajectory(self, event: viser.GuiEvent) -> None:
        if self.ctx.access.may(event.client, "drive"):
            self._ask("Trajectory", lambda: self.ctx.actions.follow(self.trajectory_request()))

    def _on_control(self, event: viser.GuiEvent) -> None:
        if not self.ctx.access.may(event.client, "drive"):
            return
        name = self.controls.value
        a = self.ctx.actions
        calls = {"Cancel": a.cancel, "Stop": a.stop, "Reset": a.reset}
        if name in calls:
            self._ask(name, calls[name])

    def _on_estop(self, event: viser.GuiEvent) -> None:
        # anyone signed in who watches the robot may stop it; only a driver may reset
        if self.ctx.access.may(event.client, "signed-in"):
            self._ask("E-stop", self.ctx.actions.estop)

    def _on_upload(self, event: viser.GuiEvent) -> None:
        if not self.ctx.access.may(event.client, "maps"):
            return
        upload = self.ctx.actions.upload_map
        if upload is None:
            self._refuse("Upload", "this console takes no map uploads")
            return
        file = self.upload.value
        if self._ask("Upload", lambda: upload(file.name, file.content)):
            self.client.add_notification(
                "Map uploaded", f"{file.name} is the active map", auto_close_seconds=5.0
            )

    # -- picking ------------------------------------------------------------------------

    def _pick(self, event: viser.GuiEvent, which: str) -> None:
        """The client's next click on the ground places ``which``; the one after sets its
        heading (toward the second point)."""
        if self.markers is None or not self.ctx.access.may(event.client, "drive"):
            return
        hx, hy, hd = self._fields(which)
        pick_pose(
            self.client,
            self.markers,
            "goal" if which == "goal" else "start",
            f"the {which}",
            on_position=lambda x, y: self._set(which, x, y, None),
            on_pose=lambda p: self._set(which, p.x, p.y, p.theta),
            keep_rad=math.radians(hd.value) if math.isfinite(hd.value) else 0.0,
        )

    def _on_set_pose(self, event: viser.GuiEvent) -> None:
        """The "Set pose" tool: pick where the robot stands and where it faces, then tell
        the localizer."""
        if self.markers is None or not self.ctx.access.may(event.client, "drive"):
            return
        set_pose = self.ctx.actions.set_pose
        if set_pose is None:
            self._refuse("Set pose", "this console cannot set the robot's pose")
            return
        markers = self.markers

        def submit(pose: Pose) -> None:
            def call() -> PoseEstimate:
                check_pose_on_map(self.ctx.grid(), pose, "pose")
                return set_pose(pose)

            estimate = self._ask("Set pose", call)
            markers.show("pose", None)
            if isinstance(estimate, PoseEstimate):
                p = estimate.pose
                self.client.add_notification(
                    "Pose set",
                    f"the localizer puts the robot at ({p.x:.2f}, {p.y:.2f}) m, "
                    f"{math.degrees(p.theta):.0f}° ({estimate.status})",
                    color="green",
                    auto_close_seconds=6.0,
                )

        pick_pose(self.client, markers, "pose", "the robot's pose", lambda x, y: None, submit)

    def _fields(self, which: str) -> tuple[Any, Any, Any]:
        if which == "goal":
            return self.goal_x, self.goal_y, self.goal_deg
        return self.start_x, self.start_y, self.start_deg

    def _set(self, which: str, x_m: float, y_m: float, heading: float | None) -> None:
        """Write a picked position (and heading) into the fields."""
        hx, hy, hd = self._fields(which)
        if which == "goal":
            self._goal_picked = True
        else:
            self.from_robot.value = False  # type: ignore[misc]
        hx.value = round(x_m, 3)
        hy.value = round(y_m, 3)
        if heading is not None:
            hd.value = round(math.degrees(heading), 1)
        self._refresh_markers()

    def _refresh_markers(self) -> None:
        if self.markers is None:
            return
        if self.goal_x.value != 0.0 or self.goal_y.value != 0.0:
            self._goal_picked = True
        goal = _shown(self.goal_x.value, self.goal_y.value, self.goal_deg.value)
        self.markers.show("goal", goal if self._goal_picked else None)
        start = None
        if not self.from_robot.value:
            start = _shown(self.start_x.value, self.start_y.value, self.start_deg.value)
        for h in (self.start_x, self.start_y, self.start_deg):
            h.visible = not self.from_robot.value
        self.markers.show("start", start)


def _shown(x_m: float, y_m: float, deg: float) -> Pose | None:
    """A marker's pose from typed fields (None while a field is not a finite number)."""
    if not all(math.isfinite(v) for v in (x_m, y_m, deg)):
        return None
    return Pose(x_m, y_m, math.radians(deg))
