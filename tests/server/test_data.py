"""server.data: the shipped maps and courses are found in a checkout and in an install."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

import server.data as data
from server.data import builtin_map, data_dir

ROOT = Path(__file__).resolve().parents[2]


def test_a_checkout_finds_its_own_maps_and_courses() -> None:
    assert data_dir("maps") == ROOT / "maps"
    assert builtin_map("warehouse.yaml").is_file()
    assert (data_dir("bench/data") / "barn" / "barn_index.json").is_file()


def test_an_install_finds_the_copy_under_share(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (tmp_path / "share" / "carga" / "maps").mkdir(parents=True)
    monkeypatch.setattr(data, "_CHECKOUT", tmp_path / "nowhere")
    monkeypatch.setattr(data, "_INSTALLED", tmp_path / "share" / "carga")
    assert data_dir("maps") == tmp_path / "share" / "carga" / "maps"
    with pytest.raises(FileNotFoundError, match=r"'bench/data'.*reinstall carga"):
        data_dir("bench/data")


def test_the_wheel_ships_every_builtin_map_and_course(tmp_path: Path) -> None:
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "-q",
            "-w",
            str(tmp_path),
            str(ROOT),
        ],
        check=True,
        capture_output=True,
    )
    (wheel,) = tmp_path.glob("carga-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    shipped = {n.split("/data/share/carga/", 1)[1] for n in names if "/data/share/carga/" in n}
    for path in sorted((ROOT / "maps").iterdir()):
        if path.suffix in (".yaml", ".png", ".map", ".md"):
            assert f"maps/{path.name}" in shipped, path.name
    courses = sorted((ROOT / "bench" / "data" / "barn" / "maps").iterdir())
    assert all(f"bench/data/barn/maps/{p.name}" in shipped for p in courses)
    assert "bench/data/barn/barn_index.json" in shipped
