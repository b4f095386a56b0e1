"""The maps the console knows: the project's built-in ``maps/`` and maps uploaded to the data
directory. Uploads are validated by loading them before they are kept."""

from __future__ import annotations

import re
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

from core.errors import MapFormatError
from core.maps import OccupancyGrid, load_map, save_map
from server.data import data_dir

#: The project's own maps (courtyard, warehouse), beside the packages.
BUILTIN_DIR = data_dir("maps")
#: Files a map may be made of.
MAP_SUFFIXES = (".yaml", ".yml", ".map", ".png", ".pgm", ".bmp")
IMAGE_SUFFIXES = (".png", ".pgm", ".bmp")


@dataclass(frozen=True)
class MapEntry:
    """A map file and where it came from."""

    id: str
    path: Path
    source: str  # "builtin" or "uploaded"


def _safe_name(name: str) -> str:
    stem = re.sub(r"[^A-Za-z0-9_.-]", "_", Path(name).name)
    if not stem or stem.startswith("."):
        raise MapFormatError(f"file name {name!r} is not usable; use letters, digits, - _ .")
    return stem


class MapStore:
    """Built-in and uploaded maps, by id (the file stem)."""

    def __init__(self, upload_dir: Path, builtin_dir: Path = BUILTIN_DIR) -> None:
        self.upload_dir = upload_dir
        self.builtin_dir = builtin_dir
        upload_dir.mkdir(parents=True, exist_ok=True)
        self._cache: dict[str, OccupancyGrid] = {}

    def entries(self) -> list[MapEntry]:
        """Every map: the YAML or ``.map`` files (images belong to their YAML)."""
        out: dict[str, MapEntry] = {}
        for source, folder in (("builtin", self.builtin_dir), ("uploaded", self.upload_dir)):
            if not folder.is_dir():
                continue
            for path in sorted(folder.rglob("*")):
                if path.suffix in (".yaml", ".yml", ".map") and not _is_side_file(path):
                    map_id = path.stem if source == "builtin" else path.parent.name
                    out.setdefault(map_id, MapEntry(map_id, path, source))
        return list(out.values())

    def get(self, map_id: str) -> MapEntry:
        """One map by id; KeyError if unknown."""
        for entry in self.entries():
            if entry.id == map_id:
                return entry
        raise KeyError(map_id)

    def grid(self, map_id: str) -> OccupancyGrid:
        """The loaded map (cached)."""
        if map_id not in self._cache:
            self._cache[map_id] = load_map(self.get(map_id).path)
        return self._cache[map_id]

    def add(self, files: dict[str, bytes], resolution_m: float | None = None) -> MapEntry:
        """Validate and keep an uploaded map: a ``.map``, a YAML with its image, or an image.

        Raises:
            MapFormatError: the files do not make a map; the message says what to send.
        """
        names = {_safe_name(n): data for n, data in files.items()}
        mains = [n for n in names if Path(n).suffix in (".yaml", ".yml", ".map")]
        images = [n for n in names if Path(n).suffix in IMAGE_SUFFIXES]
        unknown = [n for n in names if Path(n).suffix not in MAP_SUFFIXES]
        if unknown:
            raise MapFormatError(
                f"unsupported file(s) {', '.join(unknown)}; send a MobileSim or Moving AI .map, "
                "a ROS .yaml with its image, or a .png/.pgm/.bmp with resolution_m"
            )
        if len(mains) > 1:
            raise MapFormatError(f"send one map at a time; got {', '.join(mains)}")
        if not mains and len(images) != 1:
            raise MapFormatError("send a .map, a .yaml with its image, or one image")
        if not mains and resolution_m is None:
            raise MapFormatError("an image alone needs resolution_m (metres per pixel)")
        main = mains[0] if mains else images[0]
        map_id = Path(main).stem
        if any(e.id == map_id for e in self.entries()):
            raise MapFormatError(f"a map called {map_id!r} exists already; rename the file")
        with tempfile.TemporaryDirectory(dir=self.upload_dir) as tmp:
            folder = Path(tmp) / map_id
            folder.mkdir()
            for name, data in names.items():
                (folder / name).write_bytes(data)
            try:
                if mains:
                    grid = load_map(folder / main)
                else:
                    grid = load_map(folder / main, resolution_m=resolution_m)
            except MapFormatError:
                raise
            except Exception as err:  # a file no reader understands at all
                raise MapFormatError(f"{main}: not a readable map ({err})") from None
            if not mains:
                for name in names:
                    (folder / name).unlink()
                save_map(grid, folder / f"{map_id}.yaml")
            target = self.upload_dir / map_id
            shutil.move(str(folder), str(target))
        entry = self.get(map_id)
        self._cache[map_id] = grid
        return entry


def _is_side_file(path: Path) -> bool:
    """Stations and world files sit beside maps but are not maps."""
    return path.name.endswith((".stations.yaml", ".world.yaml"))
