"""Moving AI .map/.scen: the row flip, scenario cells, and the optimum on our grid."""

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from core.errors import MapFormatError
from core.maps import load_map
from core.maps.movingai import (
    Scenario,
    load_scenarios,
    movingai_to_grid_cell,
    scenario_points,
)

DATA = Path(__file__).resolve().parents[2] / "data" / "movingai"
MAPS = [("maze-32-32-2", 260), ("random-32-32-20", 100)]


def test_rows_are_flipped_so_the_first_file_row_is_the_highest_y(tmp_path: Path) -> None:
    p = tmp_path / "t.map"
    p.write_text("type octile\nheight 2\nwidth 3\nmap\n@..\n..T\n")
    grid = load_map(p)
    assert grid.shape == (2, 3) and grid.resolution_m == 1.0
    assert grid.cells.tolist() == [[0, 0, 1], [1, 0, 0]]  # row 0 = lowest y = last file row
    assert movingai_to_grid_cell(0, 0, 2) == (0, 1)  # file's top-left '@'
    assert not grid.is_free(*grid.cell_to_world(*movingai_to_grid_cell(0, 0, 2)))
    assert not grid.is_free(*grid.cell_to_world(*movingai_to_grid_cell(2, 1, 2)))


def _octile_graph(free: np.ndarray) -> coo_matrix:
    """8-connected graph, diagonals only when both side cells are free (no corner cutting)."""
    ny, nx = free.shape
    idx = np.arange(ny * nx).reshape(ny, nx)
    rows, cols, w = [], [], []
    for dy, dx in [(0, 1), (1, 0), (1, 1), (1, -1)]:
        for y in range(ny):
            for x in range(nx):
                y2, x2 = y + dy, x + dx
                if not (0 <= y2 < ny and 0 <= x2 < nx) or not (free[y, x] and free[y2, x2]):
                    continue
                if dx and dy and not (free[y + dy, x] and free[y, x + dx]):
                    continue
                rows.append(idx[y, x])
                cols.append(idx[y2, x2])
                w.append(math.hypot(dx, dy))
    return coo_matrix((w, (rows, cols)), shape=(ny * nx, ny * nx))


@pytest.mark.parametrize(("stem", "count"), MAPS)
def test_scenarios_land_on_free_cells_and_their_optimum_holds_on_our_grid(
    stem: str, count: int
) -> None:
    grid = load_map(DATA / f"{stem}.map", resolution_m=0.5, origin_xy=(10.0, -3.0))
    scens = load_scenarios(DATA / f"{stem}-even-10.scen")
    assert len(scens) == count and all(s.map_name == f"{stem}.map" for s in scens)
    nx = grid.shape[1]

    def node(xy: tuple[float, float]) -> int:
        i, j = grid.world_to_cell(*xy)
        return j * nx + i

    starts = sorted({node(scenario_points(s, grid)[0]) for s in scens})
    dist = dijkstra(_octile_graph(~grid.occupied()), directed=False, indices=starts)
    row = {n: k for k, n in enumerate(starts)}
    for s in scens:
        start, goal = scenario_points(s, grid)
        assert grid.is_free(*start) and grid.is_free(*goal)
        assert dist[row[node(start)], node(goal)] == pytest.approx(s.optimal_length, abs=1e-6)


def test_scenario_points_are_cell_centres_in_metres() -> None:
    grid = load_map(DATA / "maze-32-32-2.map", resolution_m=0.25, origin_xy=(1.0, 2.0))
    s = Scenario(0, "maze-32-32-2.map", 32, 32, (3, 0), (0, 31), 0.0)
    start, goal = scenario_points(s, grid)
    assert start == (1.0 + 3.5 * 0.25, 2.0 + 31.5 * 0.25)  # y = 0 is the top row
    assert goal == (1.0 + 0.5 * 0.25, 2.0 + 0.5 * 0.25)
    with pytest.raises(ValueError, match="32×32"):
        scenario_points(Scenario(0, "x", 64, 64, (0, 0), (1, 1), 1.0), grid)


@pytest.mark.parametrize(
    ("text", "line", "what"),
    [
        ("type octile\nheight 2\nwidth 2\nmap\n..\n.X\n", 6, "unknown terrain 'X'"),
        ("type octile\nheight 2\nwidth 2\nmap\n..\n...\n", 6, "expected 2 characters"),
        ("type octile\nheight 3\nwidth 2\nmap\n..\n..\n", 6, "expected 3 grid rows"),
        ("type octile\nheight two\nwidth 2\nmap\n", 2, "positive integer height"),
        ("type octile\nheight 2\nwidth 2\n..\n", 4, "'map'"),
    ],
)
def test_malformed_movingai_map_names_the_line(
    tmp_path: Path, text: str, line: int, what: str
) -> None:
    p = tmp_path / "bad.map"
    p.write_text(text)
    with pytest.raises(MapFormatError) as err:
        load_map(p)
    assert f"{p}:{line}:" in str(err.value) and what in str(err.value)


@pytest.mark.parametrize(
    ("text", "line", "what"),
    [
        ("version 2\n", 1, "version 1"),
        ("version 1\n1\tm.map\t32\t32\t1\t2\t3\t4\n", 2, "9 tab-separated"),
        ("version 1\n1\tm.map\t32\t32\t1\tb\t3\t4\t5.0\n", 2, "integers"),
        ("version 1\n\n1\tm.map\t32\t32\t1\t40\t3\t4\t5.0\n", 3, "outside the 32×32 map"),
    ],
)
def test_malformed_scenarios_name_the_line(tmp_path: Path, text: str, line: int, what: str) -> None:
    p = tmp_path / "bad.scen"
    p.write_text(text)
    with pytest.raises(MapFormatError) as err:
        load_scenarios(p)
    assert f"{p}:{line}:" in str(err.value) and what in str(err.value)
