"""``carga plan``: JSON on success, exit 2 with one stderr line and a typed kind on failure."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from server.cli import main


def save_room(path: Path, wall_rows: int) -> Path:
    """A 6 × 4 m room at 0.05 m/pixel (black = occupied) with a wall in the middle from the
    top down ``wall_rows`` of its 80 pixel rows (image row 0 is the top, high y)."""
    img = np.full((80, 120), 255, dtype=np.uint8)
    img[:2, :] = img[-2:, :] = 0
    img[:, :2] = img[:, -2:] = 0
    img[:wall_rows, 58:62] = 0
    Image.fromarray(img).save(path)
    return path


@pytest.fixture()
def room_png(tmp_path: Path) -> Path:
    """The room with a wall stub from y = 4 m down to 1.5 m."""
    return save_room(tmp_path / "room.png", 50)


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("planner", ["astar", "rrt", "rrtstar", "hybrid_astar"])
def test_json_result(capsys: pytest.CaptureFixture[str], room_png: Path, planner: str) -> None:
    code, out, _ = _run(
        capsys, "plan", "--map", str(room_png), "--resolution", "0.05",
        "--start", "1,3.5,0", "--goal", "5,3.5,0", "--planner", planner, "--seed", "2", "--json",
    )  # fmt: skip
    assert code == 0
    doc = json.loads(out)
    assert doc["ok"] is True and doc["planner"] == planner
    poses = np.array(doc["poses"])
    assert poses.shape[1] == 3
    lengths = np.hypot(*np.diff(poses[:, :2], axis=0).T).sum()
    assert doc["length_m"] == pytest.approx(lengths)
    # it must pass below the inflated wall end at (2.65..3.35, 1.25)
    assert doc["length_m"] > 2 * np.hypot(1.65, 2.25)
    assert set(doc) == {"ok", "planner", "length_m", "poses", "time_s", "stats"}


def test_start_in_the_inflation_is_exit_2_with_kind(
    capsys: pytest.CaptureFixture[str], room_png: Path
) -> None:
    code, out, err = _run(
        capsys, "plan", "--map", str(room_png), "--resolution", "0.05",
        "--start", "0.15,2", "--goal", "5,3", "--json",
    )  # fmt: skip
    assert code == 2
    doc = json.loads(out)
    assert doc["ok"] is False and doc["kind"] == "StartOccupied"
    assert "lower inflate_m" in doc["error"]
    assert len(err.strip().splitlines()) == 1


def test_outside_the_map_and_inside_the_inflation(
    capsys: pytest.CaptureFixture[str], room_png: Path
) -> None:
    code, _, err = _run(
        capsys, "plan", "--map", str(room_png), "--resolution", "0.05",
        "--start", "1,1", "--goal", "9,1",
    )  # fmt: skip
    assert code == 2 and "outside the map" in err
    # (1, 1) is 0.9 m from the walls: a 1.6 m inflation covers it
    code, out, _ = _run(
        capsys, "plan", "--map", str(room_png), "--resolution", "0.05",
        "--start", "1,1", "--goal", "5,1", "--inflate", "1.6", "--json",
    )  # fmt: skip
    assert code == 2 and json.loads(out)["kind"] == "StartOccupied"


@pytest.mark.parametrize("planner", ["astar", "hybrid_astar"])
def test_a_walled_off_goal_is_no_path(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, planner: str
) -> None:
    png = save_room(tmp_path / "two_rooms.png", 80)  # wall to wall: two rooms, no door
    code, out, _ = _run(
        capsys, "plan", "--map", str(png), "--resolution", "0.05",
        "--start", "1,2", "--goal", "5,2", "--planner", planner, "--json",
    )  # fmt: skip
    assert code == 2 and json.loads(out)["kind"] == "NoPath"


def test_plot_is_written(
    capsys: pytest.CaptureFixture[str], room_png: Path, tmp_path: Path
) -> None:
    png = tmp_path / "plan.png"
    code, out, _ = _run(
        capsys, "plan", "--map", str(room_png), "--resolution", "0.05",
        "--start", "1,3", "--goal", "5,3", "--smooth", "--plot", str(png),
    )  # fmt: skip
    assert code == 0 and out.startswith("astar: ")
    assert png.stat().st_size > 5000
