"""Occupancy grid maps and their nav2 ``map_server`` file format (pure numpy)."""

from __future__ import annotations

from amrdock.maps.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid
from amrdock.maps.io import load_map, save_map

__all__ = ["FREE", "OCCUPIED", "UNKNOWN", "OccupancyGrid", "load_map", "save_map"]
