"""``load_map`` / ``save_map``: one entry point for every map format carga reads and writes."""

from __future__ import annotations

from pathlib import Path

from core.maps._yamldoc import map_error
from core.maps.grid import OccupancyGrid
from core.maps.image import (
    DEFAULT_FREE_THRESH,
    DEFAULT_OCCUPIED_THRESH,
    IMAGE_SUFFIXES,
    ImageMode,
    load_image_map,
)
from core.maps.mobilesim import DEFAULT_RESOLUTION_M, load_mobilesim_map
from core.maps.movingai import load_movingai_map
from core.maps.ros import load_ros_map, save_ros_map
from core.maps.stations import (
    STATIONS_SUFFIX,
    grid_stations,
    load_stations,
    save_stations,
    stations_path_for,
    with_stations,
)

SUPPORTED = (
    ".yaml (ROS map_server), .map (MobileSim or Moving AI), images ("
    + ", ".join(IMAGE_SUFFIXES)
    + ")"
)


def _sniff_map(path: Path) -> str:
    try:
        with path.open("rb") as fh:
            first = fh.readline(64).decode("latin-1").strip()
    except OSError as exc:
        raise map_error(path, None, f"cannot read the file ({exc})") from exc
    if first.startswith("2D-Map"):
        return "mobilesim"
    if first.startswith("type "):
        return "movingai"
    raise map_error(
        path, 1, f"expected '2D-Map' (MobileSim) or 'type octile' (Moving AI), got {first!r}"
    )


def load_map(
    path: Path | str,
    *,
    resolution_m: float | None = None,
    origin_xy: tuple[float, float] | None = None,
    negate: bool = False,
    occupied_thresh: float = DEFAULT_OCCUPIED_THRESH,
    free_thresh: float = DEFAULT_FREE_THRESH,
    mode: ImageMode = "trinary",
    stations: bool = True,
) -> OccupancyGrid:
    """Load a map, choosing the reader by extension (and, for ``.map``, by the first line).

    Args:
        path: ``.yaml`` (ROS map_server), ``.map`` (MobileSim/Mapper3 or Moving AI) or an image.
        resolution_m: cell size in metres: required for a bare image; for MobileSim the
            rasterisation cell (default 0.05); for Moving AI the cell size (default 1.0). A YAML
            map sets its own, so passing one is an error.
        origin_xy: lower-left corner in metres for an image or a Moving AI map (default 0, 0).
        negate, occupied_thresh, free_thresh, mode: image interpretation (bare images only;
            a YAML map carries its own).
        stations: whether to add the stations of ``<stem>.stations.yaml`` beside the file
            (they replace stations of the same name from the map itself).

    Raises:
        MapFormatError: the file is missing, of an unknown kind, or malformed.
    """
    p = Path(path)
    if not p.is_file():
        raise map_error(p, None, "map file not found")
    name = p.name.lower()
    suffix = p.suffix.lower()
    image_options = (negate, occupied_thresh, free_thresh, mode) != (
        False,
        DEFAULT_OCCUPIED_THRESH,
        DEFAULT_FREE_THRESH,
        "trinary",
    )
    if name.endswith(STATIONS_SUFFIX) or name.endswith((".world.yaml", ".world.yml")):
        raise map_error(p, None, "this is a stations or world file, not a map; load the map")
    if suffix in (".yaml", ".yml"):
        if resolution_m is not None or origin_xy is not None or image_options:
            raise ValueError(
                f"{p}: a ROS YAML map sets its own resolution, origin and thresholds; "
                "edit the YAML instead of passing them"
            )
        grid = load_ros_map(p)
    elif suffix in IMAGE_SUFFIXES:
        if resolution_m is None:
            raise ValueError(f"{p}: an image has no scale; pass resolution_m (metres per pixel)")
        grid = load_image_map(
            p, resolution_m, origin_xy or (0.0, 0.0), negate, occupied_thresh, free_thresh, mode
        )
    elif suffix == ".map":
        if image_options:
            raise ValueError(f"{p}: negate/thresholds/mode apply to images only")
        if _sniff_map(p) == "mobilesim":
            if origin_xy is not None:
                raise ValueError(f"{p}: a MobileSim map has its own frame; origin_xy is not used")
            grid = load_mobilesim_map(p, resolution_m or DEFAULT_RESOLUTION_M)
        else:
            grid = load_movingai_map(p, resolution_m or 1.0, origin_xy or (0.0, 0.0))
    elif suffix == ".scen":
        raise map_error(p, None, "a Moving AI scenario file: load the .map it names instead")
    else:
        raise map_error(p, None, f"unknown map file type {suffix!r}; supported: {SUPPORTED}")
    side = stations_path_for(p)
    if stations and side.is_file():
        grid = with_stations(grid, load_stations(side))
    return grid


def save_map(grid: OccupancyGrid, yaml_path: Path | str) -> list[Path]:
    """Write ``<stem>.yaml`` + ``<stem>.png`` (ROS convention) and, if the grid has stations,
    ``<stem>.stations.yaml``. Returns the paths written."""
    yp = Path(yaml_path)
    written = [yp, save_ros_map(grid, yp)]
    if grid.stations:
        sp = stations_path_for(yp)
        save_stations(grid_stations(grid), sp, comment=f"stations of {yp.name}")
        written.append(sp)
    return written
