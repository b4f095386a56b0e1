"""Occupancy grids and the map file formats carga reads and writes.

``load_map(path)`` reads ROS map_server YAML+image, bare images, MobileSim/Mapper3 ``.map`` and
Moving AI ``.map``; ``save_map(grid, yaml_path)`` writes YAML+PNG. Stations live in
``<map>.stations.yaml`` (``core.maps.stations``); obstacles the map lacks in ``*.world.yaml``
(``core.maps.world``).
"""

from core.maps.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid
from core.maps.io import load_map, save_map
from core.maps.stations import Station, StationKind, load_stations, save_stations
from core.maps.world import Obstacle, World, load_world

__all__ = [
    "FREE",
    "OCCUPIED",
    "UNKNOWN",
    "Obstacle",
    "OccupancyGrid",
    "Station",
    "StationKind",
    "World",
    "load_map",
    "load_stations",
    "load_world",
    "save_map",
    "save_stations",
]
