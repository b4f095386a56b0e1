"""Map files cannot make carga allocate without bound: YAML aliases, grid cells, image pixels."""

import tracemalloc
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from core.errors import MapFormatError
from core.maps import OCCUPIED, load_map
from core.maps._yamldoc import MAX_YAML_BYTES, MAX_YAML_NODES, read_yaml
from core.maps.limits import MAX_GRID_CELLS, MAX_IMAGE_PIXELS
from core.maps.mobilesim import write_mobilesim_map


def _alias_bomb(levels: int, fan_out: int) -> str:
    """A YAML whose ``image`` value is ``fan_out ** levels`` strings written in a few lines."""
    rows = ['a0: &a0 "lol"']
    for k in range(1, levels + 1):
        rows.append(f"a{k}: &a{k} [" + ", ".join([f"*a{k - 1}"] * fan_out) + "]")
    rows += [f"image: *a{levels}", "resolution: 0.05", "origin: [0.0, 0.0, 0.0]"]
    return "\n".join(rows) + "\n"


def test_a_modest_alias_bomb_is_refused_by_name_not_described(tmp_path: Path) -> None:
    # 10**6 strings: above the cap, small enough that the unfixed reader built a message
    # out of it ("expected a text for 'image', got list [[[...").
    p = tmp_path / "bomb.yaml"
    p.write_text(_alias_bomb(levels=6, fan_out=10))
    with pytest.raises(MapFormatError, match=f"expand to more than {MAX_YAML_NODES:,}"):
        load_map(p)


def test_a_billion_laughs_is_refused_before_it_is_built(tmp_path: Path) -> None:
    # 9**9 = 387 M strings if expanded; the check counts each shared node once.
    p = tmp_path / "laughs.yaml"
    p.write_text(_alias_bomb(levels=9, fan_out=9))
    tracemalloc.start()
    try:
        with pytest.raises(MapFormatError, match=r"aliases \(\*name\) expand"):
            read_yaml(p)
        _, peak_bytes = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak_bytes < 5_000_000


def test_a_self_referring_alias_is_refused(tmp_path: Path) -> None:
    p = tmp_path / "loop.yaml"
    p.write_text("image: &a [*a]\nresolution: 0.05\norigin: [0, 0, 0]\n")
    with pytest.raises(MapFormatError, match="refers to itself"):
        read_yaml(p)


def test_a_few_aliases_below_the_cap_still_load(tmp_path: Path) -> None:
    p = tmp_path / "small.yaml"
    p.write_text("o: &o [1.0, 2.0]\nstations: {a: {xy: *o}, b: {xy: *o}}\n")
    assert read_yaml(p).get("stations", "b", "xy") == [1.0, 2.0]


def test_an_oversized_yaml_file_is_refused_by_size(tmp_path: Path) -> None:
    p = tmp_path / "big.yaml"
    p.write_text("# " + "x" * MAX_YAML_BYTES + "\n")
    with pytest.raises(MapFormatError, match="more than the limit"):
        read_yaml(p)


def test_two_points_two_km_apart_are_refused_with_extent_and_fix(tmp_path: Path) -> None:
    # At 5 cm, 2 km × 2 km is 40 001² = 1.6 G cells: the unfixed loader allocated 1.6 GB.
    p = tmp_path / "far.map"
    write_mobilesim_map(p, np.empty((0, 4)), points_mm=np.array([[0, 0], [2_000_000, 2_000_000]]))
    with pytest.raises(MapFormatError) as info:
        load_map(p)
    text = str(info.value)
    assert "2000.1 m × 2000.1 m" in text and f"{MAX_GRID_CELLS:,} cells" in text
    assert "coarser resolution (at least 0.41 m)" in text
    # The suggested resolution fits under the cap.
    grid = load_map(p, resolution_m=0.41)
    assert grid.cells.size <= MAX_GRID_CELLS
    assert grid.cells[grid.world_to_cell(0.0, 0.0)[::-1]] == OCCUPIED


def test_a_movingai_header_larger_than_the_cap_is_refused(tmp_path: Path) -> None:
    p = tmp_path / "huge.map"
    p.write_text("type octile\nheight 10000\nwidth 10000\nmap\n.\n")
    with pytest.raises(MapFormatError, match="more than the limit of 25,000,000 cells"):
        load_map(p)


def test_an_image_over_the_pixel_cap_is_refused_before_decoding(tmp_path: Path) -> None:
    side_px = int(MAX_IMAGE_PIXELS**0.5) + 1
    p = tmp_path / "big.png"
    Image.new("L", (side_px, side_px), 254).save(p)
    tracemalloc.start()
    try:
        with pytest.raises(MapFormatError, match=f"more than the limit of {MAX_IMAGE_PIXELS:,}"):
            load_map(p, resolution_m=0.05)
        _, peak_bytes = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak_bytes < side_px * side_px // 10  # never decoded (decoding is 25 MB)


def test_an_image_map_is_decoded_without_float_copies(tmp_path: Path) -> None:
    # 2000² RGB: the pixels are 12 MB, the cells 4 MB; one float64 copy of them is 96 MB.
    px = np.full((2000, 2000, 3), 254, np.uint8)
    p = tmp_path / "m.png"
    Image.fromarray(px).save(p)
    tracemalloc.start()
    try:
        grid = load_map(p, resolution_m=0.05)
        _, peak_bytes = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert grid.shape == (2000, 2000)
    assert peak_bytes < 40_000_000
