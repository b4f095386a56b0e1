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

import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
from numpy.typing import NDArray
from PIL import Image, UnidentifiedImageError

from core.errors import MapFormatError
from core.maps._yamldoc import map_error
from core.maps.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid
from core.maps.limits import check_image_pixels

ImageMode = Literal["trinary", "scale"]
IMAGE_SUFFIXES = (".png", ".bmp", ".pgm", ".ppm", ".pbm", ".jpg", ".jpeg", ".tif", ".tiff", ".gif")
DEFAULT_OCCUPIED_THRESH = 0.65
DEFAULT_FREE_THRESH = 0.196
SAVED_FREE, SAVED_OCCUPIED, SAVED_UNKNOWN = 254, 0, 205


@dataclass(frozen=True)
class GreyImage:
    """An image as integer levels, never widened to floats (a map image may be large).

    Args:
        level_sum: (H, W) sum of the colour channels, top row first.
        channels: how many colour channels were summed (1 or 3).
        full_scale: the value of a fully lit channel (255 or 65535).
        alpha: (H, W) 8-bit opacity (255 = opaque), or None.
    """

    level_sum: NDArray[np.integer]
    channels: int
    full_scale: int
    alpha: NDArray[np.uint8] | None


def read_image(path: Path | str) -> GreyImage:
    """An image's integer levels (see ``GreyImage``); lightness is the mean of the channels.

    The size is checked against ``MAX_IMAGE_PIXELS`` from the header, before decoding.
    """
    p = Path(path)
    try:
        with warnings.catch_warnings():
            # Our own cap, below Pillow's, is checked before load(); its warning is noise.
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            opened = Image.open(p)
        with opened:
            check_image_pixels(p, *opened.size)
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
    except Image.DecompressionBombError as exc:
        raise map_error(p, None, f"the image is too large to be a map: {exc}") from exc
    except (UnidentifiedImageError, OSError, ValueError) as exc:
        if isinstance(exc, MapFormatError):
            raise
        raise map_error(p, None, f"not an image that can be read (PNG, BMP, PGM…): {exc}") from exc
    if mode in ("L", "LA", "RGB", "RGBA"):
        colour = arr[..., :-1] if mode in ("LA", "RGBA") else arr
        alpha = arr[..., -1] if mode in ("LA", "RGBA") else None
        full_scale = 255
    elif mode.startswith("I;16") or mode == "I":
        colour, alpha, full_scale = np.clip(arr, 0, 65535), None, 65535
    else:
        raise map_error(p, None, f"unsupported image mode {mode!r}; save it as 8-bit grey or RGB")
    if colour.ndim == 3:
        return GreyImage(colour.sum(axis=2, dtype=np.uint16), colour.shape[2], full_scale, alpha)
    return GreyImage(colour, 1, full_scale, alpha)


def occupancy_to_cells(
    image: GreyImage,
    negate: bool,
    occupied_thresh: float,
    free_thresh: float,
    mode: ImageMode,
) -> NDArray[np.uint8]:
    """Cells (row 0 = lowest y) from an image's levels, by the map_server rule.

    The rule is applied once per possible level (a lookup table), then indexed by the image,
    so no per-pixel float array is made.
    """
    top = image.channels * image.full_scale
    light = np.arange(top + 1, dtype=np.float64) / image.channels / image.full_scale
    occ = light if negate else 1.0 - light
    table = np.full(top + 1, UNKNOWN, dtype=np.uint8)
    table[occ < free_thresh] = FREE
    table[occ > occupied_thresh] = OCCUPIED
    cells = table[image.level_sum]
    if mode == "scale" and image.alpha is not None:
        cells[image.alpha < 255] = UNKNOWN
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
    cells = occupancy_to_cells(read_image(path), negate, occupied_thresh, free_thresh, mode)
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
