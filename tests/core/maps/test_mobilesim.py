"""MobileSim / ARIA .map: every AriaCoda map loads with the right content; errors name lines."""

import math
from pathlib import Path

import numpy as np
import pytest
from scipy import ndimage

from core.errors import MapFormatError
from core.maps import OCCUPIED, load_map
from core.maps.mobilesim import (
    Cairn,
    read_mobilesim_map,
    station_cairn,
    write_mobilesim_map,
)
from core.maps.stations import Station

ARIA = Path(__file__).resolve().parents[2] / "data" / "aria"

# (file, lines, points, cairns, (x_min, y_min, x_max, y_max) of lines+points in mm),
# counts as ArMap reports them (see tests/data/aria/README.md).
EXPECTED = [
    ("triangle.map", 9, 0, 1, (0, 0, 10260, 10080)),
    ("ActivMediaLab.map", 71, 0, 1, (0, 0, 12640, 5759)),
    ("office.map", 101, 0, 1, (0, 0, 18760, 14000)),
    ("columbia.map", 470, 63311, 25, (-4780, -27000, 19560, 24680)),
]


@pytest.mark.parametrize(("name", "n_lines", "n_points", "n_cairns", "box"), EXPECTED)
def test_every_aria_map_loads(
    name: str, n_lines: int, n_points: int, n_cairns: int, box: tuple[int, ...]
) -> None:
    m = read_mobilesim_map(ARIA / name)
    assert (len(m.lines_mm), len(m.points_mm), len(m.cairns)) == (n_lines, n_points, n_cairns)
    grid = load_map(ARIA / name)
    assert grid.resolution_m == 0.05 and grid.name == name.removesuffix(".map")
    ends = np.vstack([m.lines_mm[:, :2], m.lines_mm[:, 2:], m.points_mm]) / 1000.0
    assert ends.min(axis=0) == pytest.approx(np.array(box[:2]) / 1000.0, abs=0.3)
    (ox, oy), w, h = grid.origin_xy, grid.width_m, grid.height_m
    assert np.all(ends >= (ox, oy)) and np.all(ends < (ox + w, oy + h))
    # Every point and every line's midpoint is drawn (within 1 mm: a midpoint may sit exactly
    # on a cell corner that the traversal passes on the other side).
    mids = (m.lines_mm[:, :2] + m.lines_mm[:, 2:]) / 2000.0
    for x, y in mids:
        assert grid.collides_circle(x, y, 0.001)
    ij = np.floor((m.points_mm / 1000.0 - grid.origin_xy) / grid.resolution_m).astype(int)
    assert np.all(grid.cells[ij[:, 1], ij[:, 0]] == OCCUPIED)
    assert "home" in grid.station_kinds.values()


def test_triangle_walls_are_closed_and_home_is_inside() -> None:
    grid = load_map(ARIA / "triangle.map")
    assert grid.stations == {"Home": pytest.approx((5.09, 3.58, math.radians(54)))}
    labels, _ = ndimage.label(~grid.occupied())  # 4-connected free regions
    hx, hy = grid.world_to_cell(5.09, 3.58)
    home = labels[hy, hx]
    assert home != 0
    border = np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]])
    assert home not in border


def test_columbia_goals_and_forbidden_objects() -> None:
    m = read_mobilesim_map(ARIA / "columbia.map")
    types = [c.type for c in m.cairns]
    counts = {t: types.count(t) for t in set(types)}
    assert counts == {
        "Goal": 8,
        "GoalWithHeading": 2,
        "RobotHome": 1,
        "ForbiddenLine": 12,
        "ForbiddenArea": 2,
    }
    assert m.resolution_mm == 20.0 and len(m.map_info) == 4
    grid = load_map(ARIA / "columbia.map")
    assert len(grid.stations) == 11
    assert grid.stations["Lobby door"] == pytest.approx((-1.86, -22.44, math.radians(-48.5763)))
    assert grid.station_kinds["Lobby door"] == "goal" and grid.station_kinds["home"] == "home"
    # The forbidden area x ∈ [-4.54, -3.08], y ∈ [-10.8, -7.78] is filled ...
    assert not grid.is_free(-3.81, -9.29)
    x0, y0 = grid.world_to_cell(-4.5, -10.75)
    x1, y1 = grid.world_to_cell(-3.12, -7.82)
    assert np.all(grid.cells[y0 : y1 + 1, x0 : x1 + 1] == OCCUPIED)
    # ... so the goal placed inside it is blocked; forbidden lines are drawn.
    assert not grid.is_free(*grid.stations["Inside Forbidden Area"][:2])
    assert not grid.is_free(0.54, 15.0)  # ForbiddenLine 540 19340 → 540 9020


def test_forbidden_area_rotates_about_the_map_origin() -> None:
    c = Cairn("ForbiddenArea", 0, 0, 90.0, from_to_mm=(1000, 0, 2000, 500))
    np.testing.assert_allclose(
        c.region_mm(), [[0, 1000], [0, 2000], [-500, 2000], [-500, 1000]], atol=1e-9
    )


def test_write_then_read_keeps_lines_and_stations(tmp_path: Path) -> None:
    lines = np.array([[0, 0, 4000, 0], [4000, 0, 4000, 3000], [0, 3000, 4000, 3000]])
    st = [Station("home", 0.5, 1.5, 0.0, "home"), Station("pickup_1", 3.2, 2.0, math.pi, "pickup")]
    p = tmp_path / "w.map"
    write_mobilesim_map(p, lines, [station_cairn(s) for s in st], points_mm=np.array([[10, 20]]))
    m = read_mobilesim_map(p)
    np.testing.assert_array_equal(m.lines_mm, lines)
    np.testing.assert_array_equal(m.points_mm, [[10, 20]])
    assert [(s.name, s.kind) for s in m.stations()] == [("home", "home"), ("pickup_1", "pickup")]
    assert m.stations()[1].theta_rad == pytest.approx(math.pi)


@pytest.mark.parametrize(
    ("text", "line", "what"),
    [
        ("2D-Map-Ex9\nLINES\n", 1, "format tag"),
        ("2D-Map\nLINES\n0 0 10 10\n0 0 10\n", 4, "x1 y1 x2 y2"),
        ("2D-Map\nLINES\nDATA\n5 x\n", 4, "a point x y"),
        ('2D-Map\nCairn: Goal 1 2 0 "" ICON\nLINES\n', 2, "Cairn: Type x y theta"),
        ('2D-Map\nCairn: Goal 1 two 0 "" ICON "g"\n', 2, "x y theta"),
        ('2D-Map\nCairn: ForbiddenLine 0 0 0 "" ICON ""\n', 2, "x1 y1 x2 y2"),
        ('2D-Map\nCairn: Goal 1 2 0 "" ICON "g\n', 2, "unbalanced quotes"),
        ("2D-Map\nthis is not a keyword\n", 2, "Keyword: values"),
    ],
)
def test_malformed_map_names_the_line(tmp_path: Path, text: str, line: int, what: str) -> None:
    p = tmp_path / "bad.map"
    p.write_text(text)
    with pytest.raises(MapFormatError) as err:
        load_map(p)
    assert f"{p}:{line}:" in str(err.value) and what in str(err.value)
