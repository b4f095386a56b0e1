"""Occupancy from grey-scale images, interpreted as the ROS ``map_server`` does.

The rule (wiki.ros.org/map_server, "Value Interpretation"): the pixel value x (0–255, the mean
of the colour channels) becomes the occupancy p = (255 − x)/255, or p = x/255 with ``negate``;
p > ``occupied_thresh`` is occupied, p < ``free_thresh`` is free, anything else unknown. In
``scale`` mode a pixel that is not fully opaque is unknown too (``trinary`` ignores alpha); the
in-between values that ``scale`` would turn into a gradient stay UNKNOWN here, since the grid
has three states. The image's top row is the map's highest y.

Written images use the values ROS ``map_saver`` writes: free 254, occupied 0, unknown 205.
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import numpy as np
from numpy.typing import NDArray
from PIL import Image, UnidentifiedImageError

from core.maps._yamldoc import map_error
from core.maps.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid

ImageMode = Literal["trinary", "scale"]
IMAGE_SUFFIXES = (".png", ".bmp", ".pgm", ".ppm", ".pbm", ".jpg", ".jpeg", ".tif", ".tiff", ".gif")
DEFAULT_OCCUPIED_THRESH = 0.65
DEFAULT_FREE_THRESH = 0.196
SAVED_FREE, SAVED_OCCUPIED, SAVED_UNKNOWN = 254, 0, 205


def read_image(path: Path | str) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
    """(lightness, alpha) of an image, each (H, W) in [0, 1], top row first; alpha may be None.

    Lightness is the mean of the colour channels.
    """
    p = Path(path)
    try:
        with Image.open(p) as opened:
            opened.load()
            img: Image.Image = opened
            if img.mode == "P":
                img = img.convert("RGBA" if "transparency" in img.info else "RGB")
            elif img.mode == "1":
                img = img.convert("L")
            elif img.mode == "PA":
                img = img.convert("RGBA")
            mode = img.mode
            arr = np.asarray(img)
    except FileNotFoundError as exc:
        raise map_error(p, None, "image file not found") from exc
    except (UnidentifiedImageError, OSError, ValueError) as exc:
        raise map_error(p, None, f"not an image that can be read (PNG, BMP, PGM…): {exc}") from exc
    if mode in ("L", "RGB"):
        light = arr.astype(np.float64) / 255.0
        alpha = None
    elif mode in ("LA", "RGBA"):
        light = arr[..., :-1].astype(np.float64) / 255.0
        alpha = arr[..., -1].astype(np.float64) / 255.0
    elif mode.startswith("I;16") or mode == "I":
        light = arr.astype(np.float64) / 65535.0
        alpha = None
    else:
        raise map_error(p, None, f"unsupported image mode {mode!r}; save it as 8-bit grey or RGB")
    if light.ndim == 3:
        light = light.mean(axis=2)
    return light, alpha


def occupancy_to_cells(
    light: NDArray[np.float64],
    alpha: NDArray[np.float64] | None,
    negate: bool,
    occupied_thresh: float,
    free_thresh: float,
    mode: ImageMode,
) -> NDArray[np.uint8]:
    """Cells (row 0 = lowest y) from an image's lightness, by the map_server rule."""
    occ = light if negate else 1.0 - light
    cells = np.full(occ.shape, UNKNOWN, dtype=np.uint8)
    cells[occ < free_thresh] = FREE
    cells[occ > occupied_thresh] = OCCUPIED
    if mode == "scale" and alpha is not None:
        cells[alpha < 1.0] = UNKNOWN
    return np.ascontiguousarray(cells[::-1])


def check_thresholds(occupied_thresh: float, free_thresh: float) -> None:
    """Reject thresholds outside [0, 1] or with free above occupied."""
    if not (0.0 <= free_thresh <= occupied_thresh <= 1.0):
        raise ValueError(
            "need 0 ≤ free_thresh ≤ occupied_thresh ≤ 1; "
            f"got free_thresh={free_thresh}, occupied_thresh={occupied_thresh}"
        )


def load_image_map(
    path: Path | str,
    resolution_m: float,
    origin_xy: tuple[float, float] = (0.0, 0.0),
    negate: bool = False,
    occupied_thresh: float = DEFAULT_OCCUPIED_THRESH,
    free_thresh: float = DEFAULT_FREE_THRESH,
    mode: ImageMode = "trinary",
) -> OccupancyGrid:
    """A grid from a bare image (PNG, BMP, PGM…), one pixel per cell.

    Args:
        path: the image file.
        resolution_m: cell side in metres (an image carries none).
        origin_xy: world (x, y) in metres of the lower-left corner of the bottom-left pixel.
        negate, occupied_thresh, free_thresh, mode: as in the ROS map_server YAML.
    """
    check_thresholds(occupied_thresh, free_thresh)
    light, alpha = read_image(path)
    cells = occupancy_to_cells(light, alpha, negate, occupied_thresh, free_thresh, mode)
    return OccupancyGrid(cells, float(resolution_m), origin_xy, name=Path(path).stem)


def cells_to_image(cells: NDArray[np.uint8]) -> NDArray[np.uint8]:
    """The 8-bit grey image (top row first) that map_saver would write for these cells."""
    img = np.full(cells.shape, SAVED_UNKNOWN, dtype=np.uint8)
    img[cells == FREE] = SAVED_FREE
    img[cells == OCCUPIED] = SAVED_OCCUPIED
    return np.ascontiguousarray(img[::-1])


def save_png(cells: NDArray[np.uint8], path: Path | str) -> None:
    """Write the cells as an 8-bit grey PNG (free 254, occupied 0, unknown 205)."""
    Image.fromarray(cells_to_image(cells)).save(Path(path), format="PNG")
