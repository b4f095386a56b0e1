"""Moving AI grid benchmarks: ``.map`` grids and ``.scen`` scenario files.

Format (Sturtevant 2012, movingai.com/benchmarks): a ``.map`` has the header lines
``type octile``, ``height H``, ``width W``, ``map``, then H rows of W characters; ``.`` ``G`` ``S``
are passable, ``@`` ``O`` ``T`` ``W`` are not (water is passable only from water; we treat it as
blocked). A ``.scen`` starts with ``version 1`` and has one tab-separated scenario per line:
bucket, map, width, height, start x, start y, goal x, goal y, optimal length.

Axes: Moving AI's row y = 0 is the **first** row of the file (the top) and y grows downwards.
Our grids have row 0 at the lowest y, so the file is flipped: Moving AI cell (x, y) is our cell
``(i_x, i_y) = (x, H − 1 − y)``. The picture keeps its look (north stays up) and a mirror keeps
every path length, so the optimal lengths still hold (in cells; times the resolution in metres).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from core.maps._yamldoc import map_error
from core.maps.grid import OccupancyGrid
from core.maps.limits import check_grid_cells

PASSABLE = frozenset(".GS")
BLOCKED = frozenset("@OTW")


def load_movingai_map(
    path: Path | str, resolution_m: float = 1.0, origin_xy: tuple[float, float] = (0.0, 0.0)
) -> OccupancyGrid:
    """Read a Moving AI ``.map`` (see the module docstring for the row flip)."""
    p = Path(path)
    try:
        rows = p.read_text(encoding="ascii").splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise map_error(p, None, f"cannot read the file as ASCII ({exc})") from exc
    header: dict[str, int] = {}
    for lineno, (key, want_int) in enumerate(
        (("type", False), ("height", True), ("width", True)), start=1
    ):
        parts = rows[lineno - 1].split() if len(rows) >= lineno else []
        if len(parts) != 2 or parts[0] != key:
            raise map_error(p, lineno, f"expected '{key} <value>', got {' '.join(parts)!r}")
        if want_int:
            if not parts[1].isdigit() or int(parts[1]) == 0:
                raise map_error(p, lineno, f"expected a positive integer {key}, got {parts[1]!r}")
            header[key] = int(parts[1])
    if len(rows) < 4 or rows[3].strip() != "map":
        raise map_error(p, 4, "expected the line 'map' before the grid rows")
    h, w = header["height"], header["width"]
    check_grid_cells(p, w, h, resolution_m)
    body = rows[4 : 4 + h]
    if len(body) != h:
        raise map_error(p, 4 + len(body), f"expected {h} grid rows (height {h}), got {len(body)}")
    allowed = PASSABLE | BLOCKED
    for k, row in enumerate(body, start=5):
        row = row.rstrip("\r")
        if len(row) != w:
            raise map_error(p, k, f"expected {w} characters (width {w}), got {len(row)}")
        bad = set(row) - allowed
        if bad:
            raise map_error(
                p, k, f"unknown terrain {''.join(sorted(bad))!r}; expected one of . G S @ O T W"
            )
    chars = np.frombuffer("".join(r.rstrip("\r") for r in body).encode("ascii"), dtype=np.uint8)
    blocked = np.isin(chars, [ord(c) for c in BLOCKED]).reshape(h, w)[::-1]
    return OccupancyGrid.from_array(blocked, resolution_m, origin_xy, name=p.stem)


@dataclass(frozen=True)
class Scenario:
    """One ``.scen`` line, in Moving AI cells (x = column, y = row from the top).

    Args:
        bucket: the benchmark's group number.
        map_name: the map file as named in the scenario file.
        width, height: the map's size in cells.
        start, goal: (x, y) Moving AI cells.
        optimal_length: the octile optimum without corner cutting, in cells.
        line: line number in the file.
    """

    bucket: int
    map_name: str
    width: int
    height: int
    start: tuple[int, int]
    goal: tuple[int, int]
    optimal_length: float
    line: int = 0


def load_scenarios(path: Path | str) -> list[Scenario]:
    """Read a ``.scen`` file (version 1); malformed lines raise ``MapFormatError``."""
    p = Path(path)
    try:
        rows = p.read_text(encoding="ascii").splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise map_error(p, None, f"cannot read the file as ASCII ({exc})") from exc
    first = rows[0].split() if rows else []
    if len(first) != 2 or first[0] != "version" or first[1] not in ("1", "1.0"):
        raise map_error(p, 1, f"expected 'version 1', got {' '.join(first)!r}")
    out: list[Scenario] = []
    for lineno, raw in enumerate(rows[1:], start=2):
        if not raw.strip():
            continue
        f = raw.split("\t")
        if len(f) != 9:
            f = raw.split()
        if len(f) != 9:
            raise map_error(p, lineno, f"expected 9 tab-separated columns, got {len(f)}")
        try:
            ints = [int(v) for v in (f[0], *f[2:8])]
            length = float(f[8])
        except ValueError as exc:
            raise map_error(
                p, lineno, "expected integers in columns 1 and 3-8 and a number in column 9"
            ) from exc
        bucket, w, h, sx, sy, gx, gy = ints
        if not (0 <= sx < w and 0 <= gx < w and 0 <= sy < h and 0 <= gy < h):
            raise map_error(p, lineno, f"start or goal lies outside the {w}×{h} map")
        if not (math.isfinite(length) and length >= 0):
            raise map_error(p, lineno, f"expected an optimal length ≥ 0, got {f[8]!r}")
        out.append(Scenario(bucket, f[1], w, h, (sx, sy), (gx, gy), length, lineno))
    return out


def movingai_to_grid_cell(x: int, y: int, height: int) -> tuple[int, int]:
    """Our ``(i_x, i_y)`` of Moving AI cell (x, y) on a map ``height`` rows tall."""
    return x, height - 1 - y


def scenario_points(
    scenario: Scenario, grid: OccupancyGrid
) -> tuple[tuple[float, float], tuple[float, float]]:
    """World (x, y) of the centres of the scenario's start and goal cells on ``grid``."""
    if grid.shape != (scenario.height, scenario.width):
        raise ValueError(
            f"scenario is for a {scenario.width}×{scenario.height} map; "
            f"the grid is {grid.shape[1]}×{grid.shape[0]}"
        )
    s = grid.cell_to_world(*movingai_to_grid_cell(*scenario.start, scenario.height))
    g = grid.cell_to_world(*movingai_to_grid_cell(*scenario.goal, scenario.height))
    return s, g
