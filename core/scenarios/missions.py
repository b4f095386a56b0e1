"""Randomized transport missions for the navigation benchmark: a generated map, a start and a
goal on it, and a true world with obstacles the map lacks.

Three kinds of floor, drawn per seed:

* ``rooms``: a 12 × 8 m floor split into 2 × 3 rooms by walls with one 0.9-1.2 m door each,
  a piece of furniture in some rooms; start and goal in different rooms;
* ``aisles``: a 14 × 10 m warehouse bay with three rows of 1 m deep racks, 1.6-2.2 m aisles
  and a cross aisle; start and goal in different aisles;
* ``clutter``: a 10 × 8 m hall with 8-14 mapped boxes and columns.

Unmapped obstacles (all at least 0.3 m tall, so the sonars can see them): one placed on the
path A* plans on the map, in its middle stretch, where the robot meets it head on; one to
three more anywhere; and, in half of the warehouse bays, a person walking slowly up the
cross aisle (never through a start or goal, nor through an obstacle: the lane moves sideways
until it clears every one; until session 18 a walker in 52 of seeds 1-1000 walked through a
box or pillar and stepped out of it beside the robot). Every obstacle leaves a way through: the goal
stays reachable on the true floor with the navigator's inflation (a draw that breaks this is
drawn again).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from core.errors import PlanningError
from core.geometry import Pose
from core.maps.grid import OccupancyGrid
from core.maps.raster import box_vertices, mark_disc, mark_polygon
from core.maps.world import Obstacle, World
from core.planning import plan
from core.planning.base import check_reachable

Kind = Literal["rooms", "aisles", "clutter"]
KINDS: tuple[Kind, ...] = ("rooms", "aisles", "clutter")
RESOLUTION_M = 0.05
#: Inflation with which every generated mission must stay solvable: the navigator's 0.30 m
#: plus 0.05 m, so that a gap left by an unmapped obstacle is at least 0.7 m wide (sonar
#: echoes make an obstacle look wider than it is until it is seen from the side).
SOLVABLE_INFLATE_M = 0.35
#: Start, goal and every obstacle keep this far apart (m, centre to surface).
KEEP_CLEAR_M = 0.7
#: The walker: a person's radius (m), how far it keeps from every obstacle as it walks up its
#: lane (m, surface to surface), and how far the lane may move sideways to keep that (m).
WALKER_RADIUS_M = 0.25
WALKER_CLEAR_M = 0.1
WALKER_SHIFT_M = 0.5


@dataclass(frozen=True)
class MissionSpec:
    """One generated mission.

    Args:
        seed: the seed it was drawn from.
        kind: the kind of floor.
        grid: the navigation map.
        world: obstacles the map lacks (the true floor is both).
        start, goal: the transport job.
    """

    seed: int
    kind: Kind
    grid: OccupancyGrid
    world: World
    start: Pose
    goal: Pose


class _Floor:
    """A grid under construction, drawn in metres."""

    def __init__(self, width_m: float, height_m: float) -> None:
        nx, ny = round(width_m / RESOLUTION_M), round(height_m / RESOLUTION_M)
        self.cells = np.zeros((ny, nx), dtype=np.uint8)
        self.cells[[0, -1], :] = 100
        self.cells[:, [0, -1]] = 100
        self.width_m, self.height_m = width_m, height_m

    def box(self, x0: float, y0: float, x1: float, y1: float) -> None:
        verts = box_vertices((x0 + x1) / 2, (y0 + y1) / 2, abs(x1 - x0), abs(y1 - y0))
        mark_polygon(self.cells, (0.0, 0.0), RESOLUTION_M, verts)

    def disc(self, x: float, y: float, r: float) -> None:
        mark_disc(self.cells, (0.0, 0.0), RESOLUTION_M, (x, y), r)

    def grid(self, name: str) -> OccupancyGrid:
        return OccupancyGrid.from_array(self.cells != 0, RESOLUTION_M, name=name)


Box = tuple[float, float, float, float]
#: A walker's lane: x and the y it starts from (it walks along y, off the floor at the end).
Lane = tuple[float, float] | None


def _rooms(rng: np.random.Generator) -> tuple[OccupancyGrid, list[Box], Lane]:
    f = _Floor(12.0, 8.0)
    xs, ys = (0.0, 4.0, 8.0, 12.0), (0.0, 4.0, 8.0)
    for x in xs[1:-1]:  # vertical walls, one door per room edge
        for j in range(2):
            door = rng.uniform(0.9, 1.2)
            d0 = rng.uniform(ys[j] + 0.4, ys[j + 1] - 0.4 - door)
            f.box(x - 0.05, ys[j], x + 0.05, d0)
            f.box(x - 0.05, d0 + door, x + 0.05, ys[j + 1])
    for i in range(3):  # the horizontal wall, one door per room
        door = rng.uniform(0.9, 1.2)
        d0 = rng.uniform(xs[i] + 0.4, xs[i + 1] - 0.4 - door)
        f.box(xs[i], 3.95, d0, 4.05)
        f.box(d0 + door, 3.95, xs[i + 1], 4.05)
    for i in range(3):
        for j in range(2):
            if rng.random() < 0.6:  # a table or a cupboard against a wall
                w, h = rng.uniform(0.6, 1.4), rng.uniform(0.5, 0.9)
                cx = rng.uniform(xs[i] + 1.2, xs[i + 1] - 1.2)
                y0 = ys[j] + 0.05 if rng.random() < 0.5 else ys[j + 1] - 0.05 - h
                f.box(cx - w / 2, y0, cx + w / 2, y0 + h)
    zones = [
        (xs[i] + 0.6, ys[j] + 0.6, xs[i + 1] - 0.6, ys[j + 1] - 0.6)
        for i in range(3)
        for j in range(2)
    ]
    return f.grid("rooms"), zones, None


def _aisles(rng: np.random.Generator) -> tuple[OccupancyGrid, list[Box], Lane]:
    f = _Floor(14.0, 10.0)
    aisle = rng.uniform(1.6, 2.2)
    cross = rng.uniform(5.5, 8.5)  # x of the cross aisle
    gap = rng.uniform(1.6, 2.2)
    y = 1.2 + aisle
    zones = [(1.0, 0.6, 13.0, y - 0.6)]
    for _ in range(3):
        f.box(1.5, y, cross - gap / 2, y + 1.0)
        f.box(cross + gap / 2, y, 12.5, y + 1.0)
        y_next = y + 1.0 + aisle
        zones.append((1.0, y + 1.0 + 0.6, 13.0, min(y_next, 9.8) - 0.6))
        y = y_next
    for px in rng.uniform(2.0, 12.0, size=2):  # pillars in the front aisle
        f.disc(float(px), 0.6, 0.2)
    return f.grid("aisles"), [z for z in zones if z[3] > z[1]], (cross, 0.4)


def _clutter(rng: np.random.Generator) -> tuple[OccupancyGrid, list[Box], Lane]:
    f = _Floor(10.0, 8.0)
    for _ in range(int(rng.integers(8, 15))):
        x, y = rng.uniform(1.5, 8.5), rng.uniform(1.0, 7.0)
        if rng.random() < 0.5:
            w, h = rng.uniform(0.3, 1.0), rng.uniform(0.3, 1.0)
            f.box(x - w / 2, y - h / 2, x + w / 2, y + h / 2)
        else:
            f.disc(x, y, rng.uniform(0.15, 0.4))
    return f.grid("clutter"), [(0.6, 0.6, 1.4, 7.4), (8.6, 0.6, 9.4, 7.4)], None


def _free_point(
    rng: np.random.Generator, clear: NDArray[np.float64], zone: Box
) -> tuple[float, float] | None:
    for _ in range(60):
        x, y = rng.uniform(zone[0], zone[2]), rng.uniform(zone[1], zone[3])
        ix, iy = int(x / RESOLUTION_M), int(y / RESOLUTION_M)
        if 0 <= iy < clear.shape[0] and 0 <= ix < clear.shape[1] and clear[iy, ix] >= 0.55:
            return x, y
    return None


def _obstacle(rng: np.random.Generator, name: str, x: float, y: float, big: bool) -> Obstacle:
    height = float(rng.uniform(0.3, 1.2))
    if rng.random() < 0.5:
        r = float(rng.uniform(0.15, 0.35 if big else 0.3))
        return Obstacle(name, "circle", x, y, height, radius_m=r)
    sx, sy = rng.uniform(0.3, 0.8 if big else 0.6, size=2)
    yaw = float(rng.uniform(0, math.pi))
    return Obstacle(name, "box", x, y, height, size_m=(float(sx), float(sy)), yaw=yaw)


def _solvable(grid: OccupancyGrid, obstacles: list[Obstacle], start: Pose, goal: Pose) -> bool:
    truth = World(tuple(obstacles)).rasterise(grid).inflate(SOLVABLE_INFLATE_M)
    for p in (start, goal):
        if not truth.is_free(p.x, p.y):
            return False
    try:
        check_reachable(truth, start, goal)
    except PlanningError:
        return False
    return all(
        o.at(0.0).distance_to(p.x, p.y) >= KEEP_CLEAR_M for o in obstacles for p in (start, goal)
    )


def random_mission(seed: int, kind: Kind | None = None) -> MissionSpec:
    """The mission of ``seed`` (the same seed gives the same mission)."""
    rng = np.random.default_rng(seed)
    kind = kind or KINDS[int(rng.integers(len(KINDS)))]
    for _ in range(50):
        grid, zones, lane = {"rooms": _rooms, "aisles": _aisles, "clutter": _clutter}[kind](rng)
        clear = grid.distance_to_obstacle_m()
        a, b = rng.choice(len(zones), size=2, replace=False)
        p, q = _free_point(rng, clear, zones[int(a)]), _free_point(rng, clear, zones[int(b)])
        if p is None or q is None or math.dist(p, q) < 4.0:
            continue
        start = Pose(p[0], p[1], float(rng.uniform(-math.pi, math.pi)))
        goal = Pose(q[0], q[1], float(rng.uniform(-math.pi, math.pi)))
        obstacles = place_unmapped(rng, grid, start, goal, lane)
        if obstacles is not None:
            world = World(tuple(obstacles), name=f"bench-{seed}")
            return MissionSpec(seed, kind, grid, world, start, goal)
    raise RuntimeError(f"seed {seed}: no solvable {kind} mission in 50 draws")


def place_unmapped(
    rng: np.random.Generator, grid: OccupancyGrid, start: Pose, goal: Pose, lane: Lane = None
) -> list[Obstacle] | None:
    """The unmapped obstacles of a transport job from ``start`` to ``goal`` on ``grid``.

    A blocker on the route A* plans (in its middle stretch), one to three strays and, with a
    ``lane``, maybe a walker; every draw keeps the goal reachable (see the module's notes).
    None when no route or no solvable blocker was found.
    """
    try:
        route = plan(grid, start, goal, "astar", inflate_m=SOLVABLE_INFLATE_M, smooth=True)
    except PlanningError:
        return None
    return _place(rng, grid, route.poses, start, goal, lane)


def _along(poses: NDArray[np.float64], frac: float) -> tuple[float, float]:
    """The point at ``frac`` of the polyline's length."""
    seg = np.hypot(np.diff(poses[:, 0]), np.diff(poses[:, 1]))
    s = np.concatenate([[0.0], np.cumsum(seg)])
    target = frac * s[-1]
    k = min(int(np.searchsorted(s, target, side="right")) - 1, len(seg) - 1)
    t = (target - s[k]) / max(seg[k], 1e-9)
    return tuple(poses[k, :2] + t * (poses[k + 1, :2] - poses[k, :2]))


def _place(
    rng: np.random.Generator,
    grid: OccupancyGrid,
    route: NDArray[np.float64],
    start: Pose,
    goal: Pose,
    lane: Lane,
) -> list[Obstacle] | None:
    """The unmapped obstacles: a route blocker, some strays, maybe a walker."""
    obstacles: list[Obstacle] = []
    for _ in range(20):  # the blocker: on the planned route, in its middle stretch
        x, y = _along(route, float(rng.uniform(0.35, 0.65)))
        ob = _obstacle(rng, "blocker", x, y, big=True)
        if _solvable(grid, [ob], start, goal):
            obstacles.append(ob)
            break
    else:
        return None
    clear = grid.distance_to_obstacle_m()
    for i in range(int(rng.integers(1, 4))):
        for _ in range(20):
            ny, nx = grid.shape
            x, y = (
                rng.uniform(0.5, nx * RESOLUTION_M - 0.5),
                rng.uniform(0.5, ny * RESOLUTION_M - 0.5),
            )
            if clear[int(y / RESOLUTION_M), int(x / RESOLUTION_M)] < 0.3:
                continue
            ob = _obstacle(rng, f"stray_{i + 1}", float(x), float(y), big=False)
            if _solvable(grid, [*obstacles, ob], start, goal):
                obstacles.append(ob)
                break
    if lane is not None and rng.random() < 0.5:  # a person walking up the cross aisle
        lane_x = _walker_x(grid, clear, obstacles, lane)
        if lane_x is not None and all(abs(p.x - lane_x) > 1.5 for p in (start, goal)):
            speed = float(rng.uniform(0.2, 0.4))
            walker = Obstacle(
                "walker",
                "circle",
                lane_x,
                lane[1],
                1.7,
                radius_m=WALKER_RADIUS_M,
                velocity_mps=(0.0, speed),
            )
            obstacles.append(walker)
    return obstacles


def _walker_x(
    grid: OccupancyGrid, clear: NDArray[np.float64], obstacles: list[Obstacle], lane: Lane
) -> float | None:
    """The x nearest the lane's at which a walker going up it keeps ``WALKER_CLEAR_M`` from
    every obstacle, mapped (``clear``: the map's distance field) or not; None if there is none
    within ``WALKER_SHIFT_M``. A person steps round a box; it does not walk through it."""
    assert lane is not None
    x0, y0 = lane
    need_m = WALKER_RADIUS_M + WALKER_CLEAR_M
    ys = np.arange(y0, grid.shape[0] * RESOLUTION_M - 0.5, RESOLUTION_M)
    rows = (ys / RESOLUTION_M).astype(np.intp)
    steps = round(WALKER_SHIFT_M / RESOLUTION_M)
    for k in sorted(range(-steps, steps + 1), key=lambda k: (abs(k), k)):
        x = x0 + k * RESOLUTION_M
        col = int(x / RESOLUTION_M)
        # the field runs between cell centres: a cell more keeps the margin from cell edges
        if not 0 <= col < grid.shape[1] or clear[rows, col].min() < need_m + RESOLUTION_M:
            continue
        if all(o.distance_to(x, float(y)) >= need_m for o in obstacles for y in ys):
            return x
    return None
