"""Caps on what a map file may make carga allocate, and the errors that name them.

A map comes from a disk or an upload, so its size is chosen by whoever wrote it: a YAML alias
bomb, a MobileSim file with two points kilometres apart or a huge image would otherwise take
the console's memory. Each cap is far above any real map (a 25 M-cell grid is 250 m × 250 m at
5 cm) and each error says how to fix the file.
"""

from __future__ import annotations

import math
from pathlib import Path

from core.maps._yamldoc import map_error

MAX_GRID_CELLS = 25_000_000
"""Cells of one occupancy grid (25 M bytes of cells; planning scratch is several times that)."""

MAX_IMAGE_PIXELS = MAX_GRID_CELLS
"""Pixels of a map image, checked from its header before it is decoded (one pixel per cell)."""


def check_grid_cells(
    path: Path | str, width_cells: int, height_cells: int, resolution_m: float
) -> None:
    """Refuse a grid of more than ``MAX_GRID_CELLS`` cells, naming its extent and the fix.

    Args:
        path: the map file, for the message.
        width_cells, height_cells: the grid's size in cells.
        resolution_m: the cell side in metres (for the extent in metres and the fix).

    Raises:
        MapFormatError: the grid would be larger than the cap.
    """
    cells = width_cells * height_cells
    if cells <= MAX_GRID_CELLS:
        return
    width_m, height_m = width_cells * resolution_m, height_cells * resolution_m
    # 1 % over the ratio (margins grow in cells as cells shrink), rounded up to 2 digits.
    needed_m = resolution_m * (cells / MAX_GRID_CELLS) ** 0.5 * 1.01
    step = 10.0 ** (math.floor(math.log10(needed_m)) - 1)
    coarser_m = round(math.ceil(needed_m / step) * step, 12)
    raise map_error(
        path,
        None,
        f"the map spans {width_m:.1f} m × {height_m:.1f} m, {width_cells} × {height_cells} = "
        f"{cells:,} cells at {resolution_m} m, more than the limit of {MAX_GRID_CELLS:,} cells; "
        f"use a coarser resolution (at least {coarser_m:g} m) or remove the far-away points",
    )


def check_image_pixels(path: Path | str, width_px: int, height_px: int) -> None:
    """Refuse an image of more than ``MAX_IMAGE_PIXELS`` pixels, before it is decoded."""
    pixels = width_px * height_px
    if pixels > MAX_IMAGE_PIXELS:
        raise map_error(
            path,
            None,
            f"the image is {width_px} × {height_px} = {pixels:,} pixels, more than the limit of "
            f"{MAX_IMAGE_PIXELS:,} (one pixel is one cell); scale the image down and raise the "
            "resolution (metres per pixel) by the same factor",
        )
