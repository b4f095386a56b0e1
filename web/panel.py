"""The scene's control panel: status, mission buttons, goal picking, algorithm choice with
parameters, the trajectory form, map upload, live plots and the jobs table.

Callbacks run on viser's worker threads; each hands a request to the console through the
:class:`SceneActions` callables (which block until the console answered) and shows a
refusal to the client that acted.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import viser
import viser.uplot

from core.catalogue import CONTROLLERS, DEFAULT_CONTROLLER, DEFAULT_PLANNER, PLANNERS
from core.geometry import Pose
from core.navigator import NavState
from core.params import ParamSpec, ParamValue, changed_params
from core.requests import GoalRequest, TrajectoryRequest
from core.trajectory import SHAPES
from web.access import Access
from web.draw import heading_to, ray_to_ground
from web.params import controller_params, planner_params
from web.series import RollingSeries

log = logging.getLogger("carga.web")

#: Marker callback: (which, pose or None to hide).
ShowMarker = Callable[[str, "Pose | None"], None]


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
    """

    go: Callable[[GoalRequest], object]
    follow: Callable[[TrajectoryRequest], object]
    cancel: Callable[[], object]
    stop: Callable[[], object]
    estop: Callable[[], object]
    reset: Callable[[], object]
    upload_map: Callable[[str, bytes], str] | None = None


class _ParamBox:
    """The inputs of one algorithm's parameters inside a folder, rebuilt on a new choice."""

    def __init__(self, gui: viser.GuiApi, folder: viser.GuiFolderHandle) -> None:
        self._gui = gui
        self._folder = folder
        self._params_type: type | None = None
        self._inputs: dict[str, Any] = {}

    def show(self, params_type: type, params: tuple[ParamSpec, ...]) -> None:
        """Inputs for ``params`` (some fields of ``params_type``), at their defaults."""
        for handle in self._inputs.values():
            handle.remove()
        self._inputs = {}
        self._params_type = params_type
        with self._folder:
            for p in params:
                self._inputs[p.name] = self._input(p)

    def _input(self, p: ParamSpec) -> Any:
        hint = (p.help + (f" ({p.unit})" if p.unit else "")) or None
        if p.kind == "boolean":
            return self._gui.add_checkbox(p.name, bool(p.default), hint=hint)
        if p.kind == "string":
            options = p.choices or (str(p.default),)
            return self._gui.add_dropdown(p.name, options, initial_value=str(p.default), hint=hint)
        step = 1 if p.kind == "integer" else 0.001
        value = float(p.default) if p.default is not None else 0.0
        return self._gui.add_number(
            p.name, value, min=p.minimum, max=p.maximum, step=step, hint=hint
        )

    def values(self) -> dict[str, ParamValue]:
        """The values that differ from the defaults, coerced and checked against their
        bounds by core (viser does not enforce min/max): a bad one raises a CargaError
        naming the parameter and its bound."""
        if self._params_type is None:
            return {}
        return changed_params(self._params_type, {n: h.value for n, h in self._inputs.items()})


class Panel:
    """Builds the GUI on ``server`` and keeps its handles."""

    def __init__(
        self,
        server: viser.ViserServer,
        actions: SceneActions,
        access: Access,
        show_marker: ShowMarker,
        on_clear_trail: Callable[[], None],
        plot_window_s: float = 60.0,
    ) -> None:
        self.server = server
        self.actions = actions
        self.access = access
        self._show_marker = show_marker
        gui = server.gui
        self.status = gui.add_markdown("**Status:** waiting for the robot")
        self.go = gui.add_button("Go", color="green", icon=viser.Icon.PLAYER_PLAY)
        self.controls = gui.add_button_group("Mission", ("Cancel", "Stop", "Reset"))
        self.estop = gui.add_button("E-STOP", color="red", icon=viser.Icon.HAND_STOP)
        self.go.on_click(self._on_go)
        self.controls.on_click(self._on_control)
        self.estop.on_click(self._on_estop)

        with gui.add_folder("Goal"):
            self.pick_goal = gui.add_button("Pick goal on map", icon=viser.Icon.MAP_PIN)
            self.goal_x = gui.add_number("goal x (m)", 0.0, step=0.01)
            self.goal_y = gui.add_number("goal y (m)", 0.0, step=0.01)
            self.goal_deg = gui.add_number("goal θ (°)", 0.0, step=1.0)
            self.from_robot = gui.add_checkbox("start at the robot", True)
            self.pick_start = gui.add_button("Pick start on map")
            self.start_x = gui.add_number("start x (m)", 0.0, step=0.01, visible=False)
            self.start_y = gui.add_number("start y (m)", 0.0, step=0.01, visible=False)
            self.start_deg = gui.add_number("start θ (°)", 0.0, step=1.0, visible=False)
        self.pick_goal.on_click(lambda e: self._pick(e, "goal"))
        self.pick_start.on_click(lambda e: self._pick(e, "start"))
        for h in (self.goal_x, self.goal_y, self.goal_deg, self.start_x, self.start_y):
            h.on_update(lambda _: self._refresh_markers())
        self.start_deg.on_update(lambda _: self._refresh_markers())
        self.from_robot.on_update(lambda _: self._refresh_markers())
        self._goal_picked = False

        with gui.add_folder("Planner", expand_by_default=False) as folder:
            self.planner = gui.add_dropdown(
                "planner", tuple(PLANNERS), initial_value=DEFAULT_PLANNER
            )
            self.avoid = gui.add_dropdown(
                "avoidance", ("costmap", "impedance", "none"), initial_value="costmap"
            )
            self._planner_box = _ParamBox(gui, folder)
        with gui.add_folder("Controller", expand_by_default=False) as folder:
            self.controller = gui.add_dropdown(
                "controller", tuple(CONTROLLERS), initial_value=DEFAULT_CONTROLLER
            )
            self._controller_box = _ParamBox(gui, folder)
        self._show_planner_params()
        self._show_controller_params()
        self.planner.on_update(lambda _: self._show_planner_params())
        self.controller.on_update(lambda _: self._show_controller_params())

        with gui.add_folder("Trajectory", expand_by_default=False):
            self.shape = gui.add_dropdown("shape", SHAPES, initial_value="circle")
            self.radius = gui.add_number("radius (m)", 1.0, min=0.1, max=20.0, step=0.05)
            self.duration = gui.add_number("duration (s)", 40.0, min=1.0, max=3600.0, step=1.0)
            self.run_shape = gui.add_button("Run trajectory", icon=viser.Icon.ROUTE)
        self.run_shape.on_click(self._on_trajectory)

        with gui.add_folder("Plots"):
            self.error_series = RollingSeries(1, plot_window_s)
            self.wheel_series = RollingSeries(2, plot_window_s)
            x_scale = {"x": viser.uplot.Scale(time=False, auto=True)}
            # viser 1.1.1's uPlot never draws a line in a client that first saw empty
            # arrays (measured), so the plots start from two resting samples
            self.error_plot = gui.add_uplot(
                _resting(1),
                (
                    viser.uplot.Series(label="t (s)"),
                    viser.uplot.Series(label="error (m)", stroke="#d9480f", width=2),
                ),
                title="position error",
                scales=x_scale,
                aspect=2.0,
            )
            self.wheel_plot = gui.add_uplot(
                _resting(2),
                (
                    viser.uplot.Series(label="t (s)"),
                    viser.uplot.Series(label="left (m/s)", stroke="#1c7ed6", width=2),
                    viser.uplot.Series(label="right (m/s)", stroke="#37b24d", width=2),
                ),
                title="wheel speeds",
                scales=x_scale,
                aspect=2.0,
            )
        self._last_plot_wall = 0.0

        with gui.add_folder("Jobs", expand_by_default=False):
            self.jobs = gui.add_markdown("_no jobs service_")

        with gui.add_folder("Map", expand_by_default=False):
            self.upload = gui.add_upload_button(
                "Upload map (.map or image)", icon=viser.Icon.UPLOAD, mime_type="*/*"
            )
            self.clear_trail = gui.add_button("Clear trail")
        self.upload.on_upload(self._on_upload)
        self.clear_trail.on_click(lambda _: on_clear_trail())

    def _show_planner_params(self) -> None:
        name = self.planner.value
        self._planner_box.show(PLANNERS[name].params, planner_params(name))

    def _show_controller_params(self) -> None:
        name = self.controller.value
        self._controller_box.show(CONTROLLERS[name].params, controller_params(name))

    # -- requests -----------------------------------------------------------------------

    def _ask(
        self, client: viser.ClientHandle | None, what: str, call: Callable[[], object]
    ) -> bool:
        try:
            call()
        except Exception as err:  # shown to the operator: the console says what to change
            log.info("%s refused: %s", what, err)
            if client is not None:
                client.add_notification(
                    f"{what} refused", str(err), color="red", auto_close_seconds=8.0
                )
            return False
        return True

    def goal_request(self) -> GoalRequest:
        """The goal mission the panel's fields describe."""
        start = None
        if not self.from_robot.value:
            start = Pose(self.start_x.value, self.start_y.value, math.radians(self.start_deg.value))
        return GoalRequest(
            goal=Pose(self.goal_x.value, self.goal_y.value, math.radians(self.goal_deg.value)),
            start=start,
            planner=self.planner.value,
            controller=self.controller.value,
            avoid=self.avoid.value,  # type: ignore[arg-type]
            planner_options=self._planner_box.values(),
            controller_params=self._controller_box.values(),
        )

    def _on_go(self, event: viser.GuiEvent) -> None:
        if not self.access.may(event.client, "drive"):
            return
        if not self._goal_picked:
            self._refuse(event.client, "Go", "pick a goal on the map (or type it) first")
            return
        # building the request checks the parameters: a bad one is refused like the console's
        self._ask(event.client, "Go", lambda: self.actions.go(self.goal_request()))

    def _on_trajectory(self, event: viser.GuiEvent) -> None:
        if not self.access.may(event.client, "drive"):
            return

        def follow() -> object:
            request = TrajectoryRequest(
                shape=self.shape.value,
                radius_m=float(self.radius.value),
                duration_s=float(self.duration.value),
                controller=self.controller.value,
                controller_params=self._controller_box.values(),
            )
            return self.actions.follow(request)

        self._ask(event.client, "Trajectory", follow)

    def _on_control(self, event: viser.GuiEvent) -> None:
        if not self.access.may(event.client, "drive"):
            return
        name = self.controls.value
        call = {"Cancel": self.actions.cancel, "Stop": self.actions.stop}.get(
            name, self.actions.reset
        )
        self._ask(event.client, name, call)

    def _on_estop(self, event: viser.GuiEvent) -> None:
        # anyone who can see the robot may stop it; only a driver may reset
        self._ask(event.client, "E-stop", self.actions.estop)

    def _on_upload(self, event: viser.GuiEvent) -> None:
        if not self.access.may(event.client, "maps"):
            return
        upload = self.actions.upload_map
        if upload is None:
            self._refuse(event.client, "Upload", "this console takes no map uploads")
            return
        file = self.upload.value
        if self._ask(event.client, "Upload", lambda: upload(file.name, file.content)):
            if event.client is not None:
                event.client.add_notification(
                    "Map uploaded", f"{file.name} is the active map", auto_close_seconds=5.0
                )

    def _refuse(self, client: viser.ClientHandle | None, what: str, why: str) -> None:
        if client is not None:
            client.add_notification(f"{what} refused", why, color="yellow", auto_close_seconds=6)

    # -- picking ------------------------------------------------------------------------

    def _pick(self, event: viser.GuiEvent, which: str) -> None:
        """The client's next click on the ground places ``which``; the one after sets its
        heading (toward the second point)."""
        client = event.client
        if client is None or not self.access.may(client, "drive"):
            return
        note = client.add_notification(
            f"Pick the {which}",
            "Click its position on the map, then click the point it should face.",
            with_close_button=True,
        )
        first: list[tuple[float, float]] = []

        @client.scene.on_click()
        def on_click(ev: viser.SceneClickEvent) -> None:
            xy = ray_to_ground(ev.ray_origin, ev.ray_direction)
            if xy is None:
                return
            if not first:
                first.append(xy)
                self._set(which, xy, None)
                return
            x, y = first[0]
            heading = heading_to(x, y, xy, 0.0)
            self._set(which, (x, y), heading)
            client.scene.remove_click_callback(on_click)
            note.remove()

    def _set(self, which: str, xy: tuple[float, float], heading: float | None) -> None:
        """Write a picked position (and heading) into the fields."""
        if which == "goal":
            hx, hy, hd = self.goal_x, self.goal_y, self.goal_deg
            self._goal_picked = True
        else:
            hx, hy, hd = self.start_x, self.start_y, self.start_deg
            self.from_robot.value = False  # type: ignore[misc]
            for h in (hx, hy, hd):
                h.visible = True
        hx.value = round(xy[0], 3)  # type: ignore[misc]
        hy.value = round(xy[1], 3)  # type: ignore[misc]
        if heading is not None:
            hd.value = round(math.degrees(heading), 1)  # type: ignore[misc]
        self._refresh_markers()

    def _refresh_markers(self) -> None:
        if self.goal_x.value != 0.0 or self.goal_y.value != 0.0:
            self._goal_picked = True
        goal = Pose(self.goal_x.value, self.goal_y.value, math.radians(self.goal_deg.value))
        self._show_marker("goal", goal if self._goal_picked else None)
        start = None
        if not self.from_robot.value:
            start = Pose(self.start_x.value, self.start_y.value, math.radians(self.start_deg.value))
        for h in (self.start_x, self.start_y, self.start_deg):
            h.visible = start is not None
        self._show_marker("start", start)

    # -- live state ---------------------------------------------------------------------

    def show_state(
        self,
        state: NavState,
        t_s: float,
        wheels: tuple[float, float] | None,
        estopped: bool,
        link_ok: bool,
        v: tuple[float, float] | None,
    ) -> None:
        """Status text and plot samples; the plots are resent at most 5 times a second."""
        lines = [f"**{state.status}**" + (f": {state.reason}" if state.reason else "")]
        if estopped:
            lines.insert(0, "**EMERGENCY STOP** (press Reset)")
        if not link_ok:
            lines.insert(0, "**robot link lost**")
        pose = state.pose
        if pose is not None:
            lines.append(
                f"pose ({pose.x:.2f}, {pose.y:.2f}) m, {math.degrees(pose.theta):.0f}°"
                + (f" · v {v[0]:.2f} m/s · ω {v[1]:.2f} rad/s" if v else "")
            )
        if state.status in ("planning", "moving"):
            lines.append(
                f"{state.planner} + {state.controller} · error {state.error_m:.3f} m · "
                f"zone {state.zone} · replans {state.replans}"
            )
        self.status.content = "  \n".join(lines)
        if state.status == "moving":
            self.error_series.add(t_s, state.error_m)
        if wheels is not None:
            self.wheel_series.add(t_s, *wheels)
        now = time.monotonic()
        if now - self._last_plot_wall >= 0.2:
            self._last_plot_wall = now
            for plot, series in ((self.error_plot, self.error_series),
                                 (self.wheel_plot, self.wheel_series)):  # fmt: skip
                if len(series) >= 2:
                    plot.data = series.data()

    def show_jobs(self, rows: Sequence[Mapping[str, object]] | None) -> None:
        """The jobs table (None: the console has no jobs service)."""
        if rows is None:
            self.jobs.content = "_no jobs service_"
            return
        if not rows:
            self.jobs.content = "_no jobs_"
            return
        wanted = ("id", "state", "status", "pickup", "dropoff", "from", "to", "robot", "reason")
        cols = [c for c in wanted if c in rows[0]]
        if not cols:
            cols = list(rows[0])[:4]
        head = "| " + " | ".join(cols) + " |\n|" + "---|" * len(cols) + "\n"
        body = "\n".join(
            "| " + " | ".join(str(r.get(c, "")) for c in cols) + " |" for r in rows[:20]
        )
        self.jobs.content = head + body


def _resting(columns: int) -> tuple[np.ndarray, ...]:
    """Two samples at rest (t = 0 and 1 s, every value 0): a plot's first data."""
    return (np.array([0.0, 1.0]), *(np.zeros(2) for _ in range(columns)))
