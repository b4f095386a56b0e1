"""ROS ``map_server`` maps: a YAML file naming an image (wiki.ros.org/map_server).

Keys: ``image`` (path, relative to the YAML file or absolute), ``resolution`` (m/pixel),
``origin`` ([x, y, yaw]: pose of the lower-left pixel's outer corner), ``negate`` (0/1),
``occupied_thresh``, ``free_thresh``, ``mode`` (``trinary`` default, or ``scale``; ``raw`` is
refused). The three required ones are ``image``, ``resolution`` and ``origin``; the rest default
to 0, 0.65, 0.196 and trinary (the values of the map_server documentation's example).

A non-zero yaw is refused: ``OccupancyGrid`` is axis-aligned, and map_server's own docs say
many parts of ROS ignore yaw, so silently dropping it would misplace every obstacle.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import cast

from core.maps._yamldoc import map_error, read_yaml, yaml_float
from core.maps.grid import OccupancyGrid
from core.maps.image import (
    DEFAULT_FREE_THRESH,
    DEFAULT_OCCUPIED_THRESH,
    ImageMode,
    occupancy_to_cells,
    read_image,
    save_png,
)


def load_ros_map(yaml_path: Path | str) -> OccupancyGrid:
    """Read a map_server YAML and its image; errors name the file and line."""
    doc = read_yaml(yaml_path)
    if not isinstance(doc.data, dict):
        raise doc.error("expected a mapping with image, resolution and origin keys")
    image_name = doc.text("image")
    resolution = doc.number("resolution")
    if resolution <= 0:
        raise doc.error(f"resolution must be > 0 metres per pixel, got {resolution}", "resolution")
    ox, oy, yaw = doc.numbers("origin", count=3)
    if abs(math.remainder(yaw, 2 * math.pi)) > 1e-9:
        raise doc.error(
            f"origin yaw {yaw} rad is not supported (grids are axis-aligned); rotate the image "
            "and set yaw to 0",
            "origin",
        )
    negate_value = doc.get("negate")
    if negate_value not in (None, 0, 1, True, False):
        raise doc.error(f"negate must be 0 or 1, got {negate_value!r}", "negate")
    negate = bool(negate_value)
    occ_th = doc.number("occupied_thresh", default=DEFAULT_OCCUPIED_THRESH)
    free_th = doc.number("free_thresh", default=DEFAULT_FREE_THRESH)
    if not 0.0 <= free_th <= occ_th <= 1.0:
        raise doc.error(
            f"need 0 ≤ free_thresh ≤ occupied_thresh ≤ 1, got {free_th} and {occ_th}",
            "free_thresh",
        )
    mode = doc.text("mode", default="trinary")
    if mode not in ("trinary", "scale"):
        raise doc.error(
            f"mode {mode!r} is not supported; use trinary (or scale); raw values have no "
            "free/occupied meaning",
            "mode",
        )
    image_path = Path(image_name)
    if not image_path.is_absolute():
        image_path = doc.path.parent / image_path
    if not image_path.is_file():
        raise doc.error(f"image file {str(image_path)!r} not found", "image")
    image = read_image(image_path)
    cells = occupancy_to_cells(image, negate, occ_th, free_th, cast(ImageMode, mode))
    return OccupancyGrid(cells, resolution, (ox, oy), name=doc.path.stem)


def save_ros_map(grid: OccupancyGrid, yaml_path: Path | str) -> Path:
    """Write ``<stem>.yaml`` and ``<stem>.png`` (map_saver's trinary convention).

    The values are written with full precision, so ``load_ros_map`` returns the same cells,
    resolution and origin. Returns the image path.
    """
    yp = Path(yaml_path)
    if yp.suffix.lower() not in (".yaml", ".yml"):
        raise map_error(yp, None, "a ROS map must be written to a .yaml file")
    png = yp.with_suffix(".png")
    save_png(grid.cells, png)
    ox, oy = grid.origin_xy
    text = (
        f"image: {json.dumps(png.name)}\n"
        "mode: trinary\n"
        f"resolution: {yaml_float(grid.resolution_m)}\n"
        f"origin: [{yaml_float(ox)}, {yaml_float(oy)}, 0.0]\n"
        "negate: 0\n"
        f"occupied_thresh: {DEFAULT_OCCUPIED_THRESH!r}\n"
        f"free_thresh: {DEFAULT_FREE_THRESH!r}\n"
    )
    yp.write_text(text, encoding="utf-8")
    return png
