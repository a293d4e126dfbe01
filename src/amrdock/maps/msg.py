"""``nav_msgs/OccupancyGrid`` messages of :class:`~amrdock.maps.grid.OccupancyGrid` and back."""

from __future__ import annotations

import numpy as np

from amrdock.maps.grid import OccupancyGrid
from amrdock.messages import Header, MapMetaData, OccupancyGridMsg, Point, Pose, Time

__all__ = ["grid_from_msg", "grid_to_msg"]


def grid_to_msg(grid: OccupancyGrid, stamp: Time, frame_id: str = "map") -> OccupancyGridMsg:
    """The ``/map`` message of ``grid``: cells row-major from the lowest y (as ``grid.data``),
    origin the lower-left corner of cell (0, 0) in ``frame_id`` (m, yaw 0)."""
    rows, cols = grid.shape
    info = MapMetaData(
        map_load_time=stamp,
        resolution=grid.resolution_m,
        width=cols,
        height=rows,
        origin=Pose(Point(grid.origin_xy[0], grid.origin_xy[1], 0.0)),
    )
    data = np.ascontiguousarray(grid.data, dtype=np.int8).reshape(-1)
    return OccupancyGridMsg(Header(stamp, frame_id), info, data)


def grid_from_msg(msg: OccupancyGridMsg) -> OccupancyGrid:
    """The grid of a ``/map`` message (the origin's rotation is ignored: axis-aligned maps only)."""
    data = np.asarray(msg.data, dtype=np.int8).reshape(msg.info.height, msg.info.width)
    origin = (msg.info.origin.position.x, msg.info.origin.position.y)
    return OccupancyGrid(data, float(msg.info.resolution), origin)
