"""The 3-D scene of the console: the map on the ground, the robot and what it senses and plans.

The composition root builds a :class:`Scene` with the map and the :class:`SceneActions`
callables, calls :meth:`Scene.update` with each tick's navigator snapshot (from its asyncio
loop; viser's handles may be set from any thread), :meth:`Scene.notify` with each event, and
:meth:`Scene.stop` on shutdown. This is the only module (with its helpers in ``web/``) that
imports viser.
"""

from __future__ import annotations

import contextlib
import io
import math
import threading
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import viser
from numpy.typing import NDArray

from core.geometry import Pose
from core.localization.base import PoseEstimate
from core.maps.grid import FREE, OccupancyGrid
from core.messages import Observation
from core.nav.navigator import NavState
from core.robot import P3DX, RobotModel
from web.access import Access, Authorize
from web.draw import (
    cell_points,
    map_center,
    map_image,
    segments,
    sonar_cones,
    yaw_wxyz,
)
from web.live import LiveState
from web.localization_view import BeliefLayer
from web.panel import ClientPanel, PanelContext, SceneActions
from web.picking import ARROW_HEAD_M, ARROW_LENGTH_M, Z_MARKER_M, arrow_segments
from web.trail import ChunkedTrail, TrailView
from web.uploads import guard_uploads
from web.vda5050_view import OrderLayer, status_markdown

__all__ = ["Scene", "SceneActions", "SceneOptions", "ScenePortBusy"]

Colour = Literal["blue", "green", "red", "yellow", "gray"]
Z_OBSTACLES, Z_PATH, Z_SONAR = 0.01, 0.03, 0.12
#: Event kind → notification colour (others are blue).
_COLOURS: dict[str, Colour] = {
    "arrived": "green", "failed": "red", "estop": "red", "link": "yellow",
    "watchdog": "red", "blocked": "yellow", "cancelled": "gray",
}  # fmt: skip


#: The console's default ``CARGA_MAX_MAP_UPLOAD_BYTES`` (server/settings.py), for a scene
#: built without it.
DEFAULT_MAX_UPLOAD_BYTES = 8 * 1024 * 1024


class ScenePortBusy(RuntimeError):
    """The scene could not bind the port it was given."""


@dataclass(frozen=True)
class SceneOptions:
    """How the scene is served and drawn.

    Args:
        host: address viser listens on.
        port: viser's port; 0 picks a free one.
        model: the robot (footprint and sonar poses).
        inflate_m: the planner's obstacle inflation, tinted on the map.
        cone_rad: sonar beam opening drawn (30° for the P3-DX's Polaroid transducers).
        plot_window_s: robot time shown in the live plots.
        authorize: token → (role, rights); None makes every client admin.
        title: shown in the browser tab's title bar.
        max_upload_bytes: the largest map file the scene's upload takes (the console passes
            ``CARGA_MAX_MAP_UPLOAD_BYTES``); a larger one is refused as its upload starts.
    """

    host: str = "127.0.0.1"
    port: int = 8080
    model: RobotModel = P3DX
    inflate_m: float = P3DX.radius_m + 0.05
    cone_rad: float = math.radians(30.0)
    plot_window_s: float = 60.0
    authorize: Authorize | None = None
    title: str = "carga"
    max_upload_bytes: int = DEFAULT_MAX_UPLOAD_BYTES


class Scene:
    """The viser server with the console's scene, and one control panel per client.

    The scene (map, robot, path, belief) is shared by every client; each client's GUI, its
    picked markers and its travelled trail are its own (the GUI built for its rights when it
    connects or signs in; the trail from what was travelled before it came).
    """

    def __init__(
        self,
        grid: OccupancyGrid,
        stations: Mapping[str, tuple[float, float, float]] | None,
        actions: SceneActions,
        options: SceneOptions | None = None,
    ) -> None:
        self.options = o = options or SceneOptions()
        # viser prints a URL panel even when not verbose; the console prints its own URL
        with contextlib.redirect_stdout(io.StringIO()):
            self.server = viser.ViserServer(host=o.host, port=o.port, label=o.title, verbose=False)
        if o.port != 0 and self.server.get_port() != o.port:
            # viser silently moves to the next free port; a console must not
            taken = self.server.get_port()
            self.server.stop()
            raise ScenePortBusy(
                f"the scene port {o.port} is in use (viser would have used {taken}); "
                "free it or set CARGA_VISER_PORT to another port (0 = any free port)"
            )
        self.server.gui.configure_theme(
            control_width="medium",
            show_share_button=False,
            brand_color=(28, 126, 214),
        )
        self.server.gui.main_panel.dock_right()  # beside the map, so it hides no part of it
        self.grid = grid
        #: the trail since the map was shown: where a new client's own trail starts from
        self.trail = ChunkedTrail()
        #: each connected client's own trail, by viser client id
        self.trails: dict[int, TrailView] = {}
        self._trails_lock = threading.Lock()  # guards ``trail`` and ``trails``
        self._path_drawn: NDArray[np.float64] | None = None  # held, so `is` cannot mistake
        self._last_obstacles: NDArray[np.bool_] | None = None
        self._last_notes: dict[str, float] = {}
        self._draw_map(grid, stations)
        self._build_robot(o.model)
        self._build_markers()
        self.belief = BeliefLayer(self.server.scene)
        self.order_layer = OrderLayer(self.server.scene)
        self.live = LiveState(o.plot_window_s)
        #: Each connected client's panel, by viser client id (none before it signed in).
        self.panels: dict[int, ClientPanel] = {}
        self._panels_lock = threading.Lock()  # guards ``panels`` (ticks read it)
        self._rebuild_lock = threading.Lock()  # one rebuild at a time
        self._actions = actions
        self.server.on_client_connect(self._guard_uploads)  # awaited before the panel is built
        self.server.on_client_connect(self._trail_for)
        self.server.on_client_disconnect(self._trail_gone)
        self.access = Access(self.server, o.authorize, self._rights_changed)

    def _rights_changed(self, client: viser.ClientHandle) -> None:
        """(Re)build ``client``'s panel for its rights (none while it is not signed in).

        Built outside the lock the ticks take, so a client signing in never holds up a tick.
        """
        with self._rebuild_lock:
            with self._panels_lock:
                old = self.panels.pop(client.client_id, None)
            connected = client.client_id in self.server.get_clients()
            if old is not None and connected:  # a gone client's handles need no removal
                old.remove()
            if not connected or not self.access.rights(client.client_id):
                return
            ctx = PanelContext(self._actions, self.access, self.live, lambda: self.grid,
                               lambda: self.clear_trail(client.client_id))  # fmt: skip
            panel = ClientPanel(client, ctx)
            with self._panels_lock:
                if client.client_id in self.server.get_clients():
                    self.panels[client.client_id] = panel

    def _refresh_panels(self) -> None:
        """Send every panel what changed in the live state."""
        with self._panels_lock:
            panels = list(self.panels.values())
        for panel in panels:
            panel.view.refresh()

    @property
    def port(self) -> int:
        """The port viser serves on."""
        return int(self.server.get_port())

    def stop(self) -> None:
        """Stop serving."""
        self.server.stop()

    # -- static layers ------------------------------------------------------------------

    def _draw_map(
        self, grid: OccupancyGrid, stations: Mapping[str, tuple[float, float, float]] | None
    ) -> None:
        s = self.server.scene
        cx, cy = map_center(grid)
        s.add_image(
            "/map",
            map_image(grid, self.options.inflate_m),
            grid.width_m,
            grid.height_m,
            format="png",
            position=(cx, cy, 0.0),
            cast_shadow=False,
            receive_shadow=False,
        )
        s.remove_by_name("/stations")
        for name, (x, y, theta) in (stations if stations is not None else grid.stations).items():
            s.add_frame(
                f"/stations/{name}", show_axes=False, position=(x, y, 0.0), wxyz=yaw_wxyz(theta)
            )
            s.add_icosphere(
                f"/stations/{name}/dot", radius=0.12, color=(18, 184, 134), position=(0, 0, 0.02)
            )
            s.add_line_segments(
                f"/stations/{name}/heading",
                np.array([[[0.0, 0.0, 0.02], [0.35, 0.0, 0.02]]]),
                (18, 184, 134),
                thickness=0.03,
            )
            s.add_label(
                f"/stations/{name}/label", name, position=(0.0, 0.0, 0.3), anchor="bottom-center"
            )
        # the camera looks down on the map from the south, so a click lands where it looks
        span = max(grid.width_m, grid.height_m)
        self.server.initial_camera.look_at = (cx, cy, 0.0)
        self.server.initial_camera.position = (cx, cy - 0.22 * span, 1.3 * span)
        self.server.initial_camera.fov = math.radians(55.0)
        self.server.initial_camera.up = (0.0, 0.0, 1.0)

    def set_map(self, grid: OccupancyGrid) -> None:
        """Show another map (its stations too); the trail and the obstacles are cleared."""
        self.grid = grid
        self._draw_map(grid, None)
        self.clear_trail()
        self._last_obstacles = None
        self._obstacles.visible = False

    def _build_robot(self, model: RobotModel) -> None:
        s = self.server.scene
        self._robot = s.add_frame("/robot", show_axes=False)
        length = model.length_front_m + model.length_rear_m
        s.add_box(
            "/robot/body",
            color=(214, 51, 48),
            dimensions=(length, model.width_m, 0.24),
            position=((model.length_front_m - model.length_rear_m) / 2, 0.0, 0.12),
        )
        s.add_box(
            "/robot/nose",
            color=(255, 236, 153),
            dimensions=(0.08, 0.12, 0.02),
            position=(model.length_front_m - 0.06, 0.0, 0.25),
        )
        self._sonar = s.add_line_segments(
            "/sonar/cones", np.zeros((0, 2, 3), np.float32), (77, 171, 247), thickness=0.008
        )
        self._hits = s.add_point_cloud(
            "/sonar/hits",
            np.zeros((0, 3), np.float32),
            (250, 176, 5),
            point_size=0.07,
            point_shape="circle",
            precision="float32",
        )
        res = self.grid.resolution_m
        self._obstacles = s.add_point_cloud(
            "/obstacles",
            np.zeros((1, 3), np.float32),
            (224, 49, 49),
            point_size=res,
            point_shape="square",
            precision="float32",
            visible=False,
        )

    def _build_markers(self) -> None:
        s = self.server.scene
        self._path = s.add_line_segments(
            "/path", np.zeros((0, 2, 3), np.float32), (28, 126, 214), thickness=0.035
        )
        self._ref_path = s.add_line_segments(
            "/reference_path", np.zeros((0, 2, 3), np.float32), (247, 103, 7), thickness=0.02
        )
        self._reference = s.add_icosphere(
            "/reference", radius=0.06, color=(247, 103, 7), position=(0, 0, 0.06), visible=False
        )
        # the mission's goal, seen by everyone (what a client picks is in its own scene)
        colour = (55, 178, 77)
        self._target = s.add_frame("/marker/target", show_axes=False, visible=False)
        s.add_icosphere("/marker/target/dot", radius=0.09, color=colour, position=(0, 0, 0.05))
        s.add_line_segments(
            "/marker/target/heading",
            arrow_segments(ARROW_LENGTH_M, ARROW_HEAD_M, Z_MARKER_M),
            colour,
            thickness=0.04,
        )

    def _show_target(self, pose: Pose | None) -> None:
        """Show the mission's goal (None hides it)."""
        if pose is None:
            self._target.visible = False
            return
        self._target.position = (pose.x, pose.y, 0.0)
        self._target.wxyz = yaw_wxyz(pose.theta)
        self._target.visible = True

    async def _guard_uploads(self, client: viser.ClientHandle) -> None:
        """Refuse a client's oversize uploads at their start (viser awaits async connect
        callbacks in order, before it hands the others to its threads)."""
        guard_uploads(client, self.options.max_upload_bytes)

    def _trail_for(self, client: viser.ClientHandle) -> None:
        """A connecting client's own trail, starting with what was travelled so far (drawn
        outside the lock the ticks take)."""
        with self._trails_lock:
            view = self.trails[client.client_id] = TrailView(client.scene, self.trail)
        view.draw()

    def _trail_gone(self, client: viser.ClientHandle) -> None:
        with self._trails_lock:
            self.trails.pop(client.client_id, None)  # its scene went with it

    def set_vda5050(self, snapshot: Mapping[str, Any] | None) -> None:
        """Draw the VDA 5050 order (None: no link) and its line in every panel."""
        text = status_markdown(self.order_layer.show(snapshot))
        if text != self.live.vda5050:  # called twice a second: panels only when it changed
            self.live.vda5050 = text
            self._refresh_panels()

    def clear_trail(self, client_id: int | None = None) -> None:
        """Forget the travelled trail on one client's screen (``client_id``), or on every
        screen and for clients still to come (None: a new map)."""
        with self._trails_lock:
            if client_id is None:
                self.trail.clear()
                views = list(self.trails.values())
            else:
                views = [v for k, v in self.trails.items() if k == client_id]
        for view in views:
            view.clear()

    # -- live state ---------------------------------------------------------------------

    def update(
        self,
        state: NavState,
        obs: Observation | None,
        *,
        obstacles: NDArray[np.bool_] | None = None,
        reference_xy: NDArray[np.float64] | None = None,
        estopped: bool = False,
        link_ok: bool = True,
        localization: PoseEstimate | None = None,
        particles: NDArray[np.float64] | None = None,
    ) -> None:
        """Draw one tick: the robot, sonar, trail, mission path and target, and the panel.

        Args:
            state: the navigator's snapshot.
            obs: the robot's report this tick (pose on the map, wheel speeds, sonar).
            obstacles: the obstacle layer's marked cells (shaped like the map), when they
                changed; None keeps what is drawn.
            reference_xy: a formula trajectory's curve (N×2, m) when a new one starts.
            estopped: the robot is emergency-stopped.
            link_ok: the robot link is up.
            localization: the localizer's estimate (None hides the belief).
            particles: a fresh decimated particle cloud (N×3 map poses); None keeps the last.
        """
        pose = obs.pose if obs is not None else state.pose
        with self.server.atomic():
            if pose is not None:
                self._robot.position = (pose.x, pose.y, 0.0)
                self._robot.wxyz = yaw_wxyz(pose.theta)
                self._extend_trails(pose)
            if obs is not None:
                cones, hits = sonar_cones(
                    obs.pose,
                    self.options.model.sonar_poses,
                    obs.sonar_ranges_m,
                    self.options.cone_rad,
                    Z_SONAR,
                )
                self._sonar.points = cones
                self._hits.points = hits
            self._draw_mission(state, reference_xy)
            if obstacles is not None:
                self._draw_obstacles(obstacles)
            self.belief.show(localization, particles)
        wheels = (obs.left_mps, obs.right_mps) if obs is not None else None
        v = (obs.v_mps, obs.omega_radps) if obs is not None else None
        t_s = obs.t_s if obs is not None else state.t_s
        self.live.tick(state, t_s, wheels, estopped, link_ok, v)
        self._refresh_panels()

    def _extend_trails(self, pose: Pose) -> None:
        with self._trails_lock:
            self.trail.append(pose.x, pose.y)
            views = list(self.trails.values())
        for view in views:
            view.append(pose.x, pose.y)

    def _draw_mission(self, state: NavState, reference_xy: NDArray[np.float64] | None) -> None:
        path = state.path
        if path is not self._path_drawn:
            self._path_drawn = path
            if path is not None and len(path) >= 2:
                self._path.points = segments(path, Z_PATH)
                self._path.visible = True
            else:
                self._path.visible = False
        if reference_xy is not None and len(reference_xy) >= 2:
            self._ref_path.points = segments(reference_xy, Z_PATH)
            self._ref_path.visible = True
        elif state.mode != "trajectory":
            self._ref_path.visible = False
        ref = state.reference
        active = state.status in ("planning", "moving")
        if ref is not None and active:
            self._reference.position = (ref.x_m, ref.y_m, 0.06)
            self._reference.visible = True
        else:
            self._reference.visible = False
        self._show_target(state.goal if state.goal is not None and active else None)

    def _draw_obstacles(self, marked: NDArray[np.bool_]) -> None:
        if marked.shape != self.grid.shape:
            return  # a snapshot of the previous map
        unmapped = marked & (self.grid.cells == FREE)
        if self._last_obstacles is not None and np.array_equal(unmapped, self._last_obstacles):
            return
        self._last_obstacles = unmapped
        if not unmapped.any():
            self._obstacles.visible = False
            return
        self._obstacles.points = cell_points(self.grid, unmapped, Z_OBSTACLES)
        self._obstacles.visible = True

    # -- events and jobs ----------------------------------------------------------------

    def notify(self, kind: str, detail: str) -> None:
        """Tell every connected client about an event (the same kind at most every 2 s)."""
        now = time.monotonic()
        if now - self._last_notes.get(kind, -math.inf) < 2.0:
            return
        self._last_notes[kind] = now
        colour: Colour = _COLOURS.get(kind, "blue")
        for client in self.server.get_clients().values():
            client.add_notification(
                kind.capitalize(),
                detail,
                color=colour,
                auto_close_seconds=6.0,
            )

    def set_jobs(self, rows: Sequence[Mapping[str, object]] | None) -> None:
        """Show the transport jobs (None: the console has no jobs service)."""
        self.live.set_jobs(rows)
        self._refresh_panels()
