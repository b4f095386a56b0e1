"""Stations files and world files: parsing, errors with lines, round trips, rasterising."""

import math
from pathlib import Path

import numpy as np
import pytest

from core.errors import MapFormatError
from core.maps import (
    OCCUPIED,
    Obstacle,
    OccupancyGrid,
    Station,
    World,
    load_map,
    load_stations,
    load_world,
    save_map,
    save_stations,
)
from core.maps.stations import infer_kind, stations_path_for
from core.maps.world import save_world


def test_stations_file_round_trip_and_kind_from_name(tmp_path: Path) -> None:
    p = tmp_path / "m.stations.yaml"
    p.write_text(
        "stations:\n"
        "  dock_a: {x: 1.0, y: 2.0}\n"
        "  pickup_7: {x: 3, y: 4, theta: 1.5}\n"
        "  Bay 3: {x: -1.5, y: 0.25, theta: -3.0, kind: dropoff}\n"
        "  spot: {x: 0, y: 0}\n"
    )
    got = load_stations(p)
    assert got == [
        Station("dock_a", 1.0, 2.0, 0.0, "dock"),
        Station("pickup_7", 3.0, 4.0, 1.5, "pickup"),
        Station("Bay 3", -1.5, 0.25, -3.0, "dropoff"),
        Station("spot", 0.0, 0.0, 0.0, "goal"),
    ]
    q = tmp_path / "again.stations.yaml"
    save_stations(got, q)
    assert load_stations(q) == got
    assert infer_kind("Home") == "home" and infer_kind("dropoff") == "dropoff"
    assert stations_path_for(tmp_path / "x.yaml") == tmp_path / "x.stations.yaml"
    assert stations_path_for(tmp_path / "x.map") == tmp_path / "x.stations.yaml"


@pytest.mark.parametrize(
    ("text", "line", "what"),
    [
        ("stations:\n  a: {x: 1.0}\n", 2, "expected a number for 'stations.a.y'"),
        ("stations:\n  a: {x: 1, y: 2, kind: shelf}\n", 2, "kind must be one of"),
        ("stations:\n  a: {x: 1, y: 2}\n  b: 5\n", 3, "expected a mapping at 'stations.b'"),
        ("other: 1\n", 1, "top-level key 'stations:'"),
        ("stations:\n  a: {x: 1, y: [2\n", 3, "not valid YAML"),
    ],
)
def test_malformed_stations_name_the_line(tmp_path: Path, text: str, line: int, what: str) -> None:
    p = tmp_path / "s.stations.yaml"
    p.write_text(text)
    with pytest.raises(MapFormatError) as err:
        load_stations(p)
    assert f"{p}:{line}:" in str(err.value) and what in str(err.value)


def test_load_map_adds_the_stations_file_beside_it(tmp_path: Path) -> None:
    grid = OccupancyGrid.from_array(np.zeros((10, 10), bool), 0.1, stations={"a": (0.5, 0.5, 0)})
    save_map(grid, tmp_path / "room.yaml")
    (tmp_path / "room.stations.yaml").write_text(
        "stations:\n  a: {x: 0.2, y: 0.3, kind: dock}\n  pickup_1: {x: 0.7, y: 0.8}\n"
    )
    got = load_map(tmp_path / "room.yaml")
    assert got.stations == {"a": (0.2, 0.3, 0.0), "pickup_1": (0.7, 0.8, 0.0)}
    assert got.station_kinds == {"a": "dock", "pickup_1": "pickup"}
    assert load_map(tmp_path / "room.yaml", stations=False).stations == {}


WORLD = """\
map: room.yaml
obstacles:
  - {name: crate, shape: box, x: 0.5, y: 0.5, size_m: [0.2, 0.4], yaw: 0.0, height_m: 0.4}
  - {name: low, shape: circle, x: 1.5, y: 0.5, radius_m: 0.15, height_m: 0.1}
  - {name: walker, shape: circle, x: 1.0, y: 1.5, radius_m: 0.1, height_m: 1.7,
     velocity_mps: [0.5, 0.0]}
"""


def test_world_rasterises_over_a_map_by_time_and_height(tmp_path: Path) -> None:
    save_map(OccupancyGrid.from_array(np.zeros((20, 20), bool), 0.1), tmp_path / "room.yaml")
    (tmp_path / "room.world.yaml").write_text(WORLD)
    world = load_world(tmp_path / "room.world.yaml")
    assert world.name == "room" and world.map_path == tmp_path / "room.yaml"
    assert [o.name for o in world.obstacles] == ["crate", "low", "walker"]
    true = world.true_grid()
    assert not true.is_free(0.5, 0.65) and true.is_free(0.65, 0.5)  # 0.2 wide, 0.4 tall box
    assert not true.is_free(1.5, 0.5) and not true.is_free(1.05, 1.5)
    later = world.true_grid(t_s=1.0)
    assert later.is_free(1.05, 1.5) and not later.is_free(1.5, 1.5)  # walked 0.5 m along +x
    seen = world.true_grid(min_height_m=0.25)  # what a sonar 25 cm up can see
    assert seen.is_free(1.5, 0.5) and not seen.is_free(0.5, 0.5)
    assert load_map(tmp_path / "room.yaml").occupied().sum() == 0  # the map is left alone
    # The true grid blocks a ray that the map lets through.
    assert true.raycast(0.05, 0.55, 0.0, 2.0) == pytest.approx(0.35)
    assert world.obstacles[0].contains(0.55, 0.65) and not world.obstacles[0].contains(0.65, 0.5)
    assert world.obstacles[1].distance_to(1.5, 1.0) == pytest.approx(0.35)


def test_world_save_load_round_trip(tmp_path: Path) -> None:
    w = World(
        (
            Obstacle("a", "box", 1.0, 2.0, 0.3, size_m=(0.5, 0.25), yaw=math.pi / 6),
            Obstacle("b", "circle", -1.0, 0.5, 1.2, radius_m=0.2, velocity_mps=(0.1, -0.2)),
        ),
        tmp_path / "m.yaml",
        "m",
    )
    save_world(w, tmp_path / "m.world.yaml", comment="test world")
    assert load_world(tmp_path / "m.world.yaml") == w


def test_rotated_box_is_drawn_rotated() -> None:
    grid = OccupancyGrid.from_array(np.zeros((40, 40), bool), 0.05)
    w = World((Obstacle("bar", "box", 1.0, 1.0, 0.5, size_m=(1.0, 0.1), yaw=math.pi / 2),))
    g = w.rasterise(grid)
    assert not g.is_free(1.0, 1.4) and g.is_free(1.4, 1.0)
    assert (g.cells == OCCUPIED).sum() == pytest.approx(20 * 2, abs=4)


@pytest.mark.parametrize(
    ("text", "line", "what"),
    [
        ("obstacles:\n  - {shape: cone, x: 0, y: 0, height_m: 1}\n", 2, "circle or box"),
        ("obstacles:\n  - {shape: circle, x: 0, y: 0, height_m: 1}\n", 2, "'obstacles.0.radius_m'"),
        ("obstacles:\n  - {shape: box, x: 0, y: 0, size_m: [1], height_m: 1}\n", 2, "2 numbers"),
        (
            "obstacles:\n  - shape: circle\n    x: 0\n    y: 0\n"
            "    radius_m: -1\n    height_m: 1\n",
            5,
            "radius_m must be > 0",
        ),
        (
            "obstacles:\n  - {name: a, shape: circle, x: 0, y: 0, radius_m: 1, height_m: 1}\n"
            "  - {name: a, shape: circle, x: 1, y: 0, radius_m: 1, height_m: 1}\n",
            3,
            "used twice",
        ),
        ("obstacles: 3\n", 1, "list of obstacles"),
    ],
)
def test_malformed_world_names_the_line(tmp_path: Path, text: str, line: int, what: str) -> None:
    p = tmp_path / "w.world.yaml"
    p.write_text(text)
    with pytest.raises(MapFormatError) as err:
        load_world(p)
    assert f"{p}:{line}:" in str(err.value) and what in str(err.value)


def test_load_map_refuses_what_is_not_a_map(tmp_path: Path) -> None:
    for name, what in [
        ("x.scen", "scenario file"),
        ("x.txt", "unknown map file type"),
        ("x.world.yaml", "not a map"),
        ("x.stations.yaml", "not a map"),
        ("x.map", "expected '2D-Map'"),
    ]:
        (tmp_path / name).write_text("hello\n")
        with pytest.raises(MapFormatError, match=what):
            load_map(tmp_path / name)
    with pytest.raises(MapFormatError, match="not found"):
        load_map(tmp_path / "missing.yaml")
