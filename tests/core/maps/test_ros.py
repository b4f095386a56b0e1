"""ROS map_server YAML + image: the value rule, errors that name the line, exact round trip."""

from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from PIL import Image

from core.errors import MapFormatError
from core.maps import FREE, OCCUPIED, UNKNOWN, OccupancyGrid, load_map, save_map
from core.maps.image import load_image_map
from core.maps.ros import load_ros_map


def _write(tmp: Path, yaml_text: str, pixels: np.ndarray, image: str = "m.png") -> Path:
    Image.fromarray(pixels).save(tmp / image)
    p = tmp / "m.yaml"
    p.write_text(yaml_text)
    return p


BASE = "image: m.png\nresolution: 0.1\norigin: [1.0, -2.0, 0.0]\n"


def test_pixel_values_follow_the_map_server_rule(tmp_path: Path) -> None:
    # Row 0 of the image is the top (highest y).
    px = np.array([[0, 254, 205], [100, 60, 255]], np.uint8)
    grid = load_map(_write(tmp_path, BASE + "occupied_thresh: 0.65\nfree_thresh: 0.196\n", px))
    # occupancy p = (255 - x)/255: 0→1.0 occ, 254→0.004 free, 205→0.196 unknown,
    # 100→0.61 unknown, 60→0.76 occ, 255→0 free
    assert grid.cells.tolist() == [[UNKNOWN, OCCUPIED, FREE], [OCCUPIED, FREE, UNKNOWN]]
    assert grid.resolution_m == 0.1 and grid.origin_xy == (1.0, -2.0)
    assert grid.is_free(1.15, -1.95) is False  # bottom-left cell = image row 1, col 0 (x=100)


def test_negate_and_thresholds(tmp_path: Path) -> None:
    px = np.array([[0, 255, 128]], np.uint8)
    g = load_map(_write(tmp_path, BASE + "negate: 1\noccupied_thresh: 0.9\nfree_thresh: 0.1\n", px))
    assert g.cells.tolist() == [[FREE, OCCUPIED, UNKNOWN]]


def test_colour_is_averaged_and_scale_mode_reads_alpha(tmp_path: Path) -> None:
    rgba = np.zeros((1, 3, 4), np.uint8)
    rgba[0, 0] = (255, 255, 255, 255)  # white, opaque: free
    rgba[0, 1] = (255, 255, 0, 255)  # mean 170 → p = 0.33: unknown
    rgba[0, 2] = (255, 255, 255, 100)  # white but transparent
    trinary = load_map(_write(tmp_path, BASE, rgba))
    assert trinary.cells.tolist() == [[FREE, UNKNOWN, FREE]]
    scale = load_map(_write(tmp_path, BASE + "mode: scale\n", rgba))
    assert scale.cells.tolist() == [[FREE, UNKNOWN, UNKNOWN]]


@pytest.mark.parametrize(
    ("text", "line", "what"),
    [
        (BASE.replace("0.1", "fast"), 2, "expected a number for 'resolution'"),
        (BASE.replace("0.1", "-0.1"), 2, "resolution must be > 0"),
        (BASE.replace("[1.0, -2.0, 0.0]", "[1.0, 2.0]"), 3, "list of 3 numbers"),
        (BASE.replace(", 0.0]", ", 0.5]"), 3, "yaw 0.5 rad is not supported"),
        (BASE + "mode: raw\n", 4, "mode 'raw' is not supported"),
        (BASE + "negate: 2\n", 4, "negate must be 0 or 1"),
        (BASE + "free_thresh: 0.9\n", 4, "free_thresh ≤ occupied_thresh"),
        (BASE.replace("m.png", "nope.png"), 1, "not found"),
        ("resolution: 0.1\norigin: [0, 0, 0]\n", 1, "expected a text for 'image'"),
        (BASE + "negate: [0\n", 5, "not valid YAML"),
    ],
)
def test_malformed_yaml_names_file_and_line(
    tmp_path: Path, text: str, line: int, what: str
) -> None:
    p = _write(tmp_path, text, np.zeros((2, 2), np.uint8))
    with pytest.raises(MapFormatError) as err:
        load_ros_map(p)
    assert f"{p}:{line}:" in str(err.value)
    assert what in str(err.value)


def test_a_broken_image_is_a_map_format_error(tmp_path: Path) -> None:
    (tmp_path / "m.png").write_bytes(b"not a png")
    (tmp_path / "m.yaml").write_text(BASE)
    with pytest.raises(MapFormatError, match="m.png"):
        load_map(tmp_path / "m.yaml")


@settings(max_examples=25, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    cells=arrays(
        np.uint8,
        st.tuples(st.integers(1, 20), st.integers(1, 20)),
        elements=st.sampled_from([FREE, OCCUPIED, UNKNOWN]),
    ),
    res=st.floats(1e-3, 10.0),
    ox=st.floats(-1e4, 1e4),
    oy=st.floats(-1e4, 1e4),
)
def test_save_then_load_is_exact(
    tmp_path: Path, cells: np.ndarray, res: float, ox: float, oy: float
) -> None:
    grid = OccupancyGrid(cells, res, (ox, oy), {"dock": (oy, -ox, res)}, station_kinds={})
    written = save_map(grid, tmp_path / "rt.yaml")
    assert [p.name for p in written] == ["rt.yaml", "rt.png", "rt.stations.yaml"]
    back = load_map(tmp_path / "rt.yaml")
    np.testing.assert_array_equal(back.cells, grid.cells)
    assert back.resolution_m == res and back.origin_xy == (ox, oy)
    assert back.stations == grid.stations and back.station_kinds == {"dock": "dock"}


@pytest.mark.parametrize("fmt", ["PNG", "BMP", "PPM"])
def test_bare_image_with_a_resolution(tmp_path: Path, fmt: str) -> None:
    px = np.full((4, 6), 255, np.uint8)
    px[0, :] = 0  # top row black: the highest y is a wall
    ext = {"PNG": "png", "BMP": "bmp", "PPM": "pgm"}[fmt]
    path = tmp_path / f"room.{ext}"
    Image.fromarray(px).save(path, format=fmt)
    grid = load_map(path, resolution_m=0.5, origin_xy=(-1.0, 0.0))
    assert grid.shape == (4, 6) and grid.name == "room"
    assert grid.cells[3].tolist() == [OCCUPIED] * 6 and not grid.cells[:3].any()
    assert grid.width_m == 3.0 and grid.origin_xy == (-1.0, 0.0)
    same = load_image_map(path, 0.5, (-1.0, 0.0))
    np.testing.assert_array_equal(same.cells, grid.cells)
    with pytest.raises(ValueError, match="resolution_m"):
        load_map(path)
