"""Every pose argument of every ``carga`` command takes negative coordinates as typed."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from server.cli import build_parser, join_negative_values, main


@pytest.fixture()
def negative_room(tmp_path: Path) -> Path:
    """A 6 × 4 m empty walled room whose origin is (-3, -2), as ROS maps often have."""
    img = np.full((80, 120), 254, dtype=np.uint8)
    img[:2, :] = img[-2:, :] = 0
    img[:, :2] = img[:, -2:] = 0
    Image.fromarray(img).save(tmp_path / "room.png")
    yaml_path = tmp_path / "room.yaml"
    yaml_path.write_text("image: room.png\nresolution: 0.05\norigin: [-3.0, -2.0, 0.0]\n")
    return yaml_path


def _json(capsys: pytest.CaptureFixture[str], *argv: str) -> dict:
    code = main(list(argv))
    out, err = capsys.readouterr()
    assert code == 0, err
    return json.loads(out)


def test_plan_start_and_goal_take_negative_coordinates(
    capsys: pytest.CaptureFixture[str], negative_room: Path
) -> None:
    doc = _json(
        capsys, "plan", "--map", str(negative_room), "--start", "-2.0,-0.5",
        "--goal", "-0.5,-1.5,-1.57", "--json",
    )  # fmt: skip
    poses = np.array(doc["poses"])
    assert poses[0, :2].tolist() == pytest.approx([-2.0, -0.5], abs=0.05)
    assert poses[-1, :2].tolist() == pytest.approx([-0.5, -1.5], abs=0.05)
    args = build_parser().parse_args(
        ["plan", "--map", "m.yaml", "--start", "-2,-0.5", "--goal", "-0.5,-1.5,-1.57"]
    )
    assert (args.start, args.goal) == ((-2.0, -0.5), (-0.5, -1.5, -1.57))


def test_mission_start_and_goal_take_negative_coordinates(
    capsys: pytest.CaptureFixture[str], negative_room: Path
) -> None:
    doc = _json(
        capsys, "mission", "--map", str(negative_room), "--start", "-2.0,-0.5,0",
        "--goal", "-0.5,-1.0", "--json",
    )  # fmt: skip
    assert doc["reached"] is True and doc["collisions"] == 0
    assert doc["path_length_m"] == pytest.approx(np.hypot(1.5, 0.5), rel=0.25)


def test_track_to_takes_a_negative_end_point(capsys: pytest.CaptureFixture[str]) -> None:
    doc = _json(
        capsys, "track", "--shape", "line", "--to", "-2.0,-0.5", "--duration", "20",
        "--json",
    )  # fmt: skip
    assert doc["ok"] is True
    args = build_parser().parse_args(
        ["track", "--shape", "line", "--to", "-2,-0.5", "--duration", "1"]
    )
    assert args.to == (-2.0, -0.5)


def test_only_negative_number_lists_after_an_option_are_joined() -> None:
    argv = ["plan", "--start", "-2,-0.5", "--goal=-1,1", "--x", "-1e3,2", "-v", "-3,4", "home"]
    assert join_negative_values(argv) == [
        "plan", "--start=-2,-0.5", "--goal=-1,1", "--x=-1e3,2", "-v", "-3,4", "home",
    ]  # fmt: skip
    assert join_negative_values(["--start", "-x,1", "--", "-1,2"]) == [
        "--start",
        "-x,1",
        "--",
        "-1,2",
    ]
