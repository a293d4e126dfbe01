"""A 2D occupancy grid in the ``map`` frame."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["FREE", "OCCUPIED", "UNKNOWN", "OccupancyGrid"]

FREE = 0
OCCUPIED = 100
UNKNOWN = -1


@dataclass(frozen=True)
class OccupancyGrid:
    """``nav_msgs/OccupancyGrid`` semantics.

    ``data`` is int8 ``(rows, cols)`` with values ``FREE`` (0), ``OCCUPIED``
    (100) or ``UNKNOWN`` (-1); row 0 is the *lowest* y (as in ROS, unlike the
    PGM file). Cell ``(r, c)`` covers ``origin + [c, r] * resolution`` to one
    cell further; ``origin_xy`` (m) is the lower-left corner of cell (0, 0) in
    ``map`` and the grid is axis-aligned (origin yaw 0).
    """

    data: NDArray[np.int8]
    resolution_m: float
    origin_xy: tuple[float, float]

    @property
    def shape(self) -> tuple[int, int]:
        return (int(self.data.shape[0]), int(self.data.shape[1]))

    def cell_centers(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """x ``(cols,)`` and y ``(rows,)`` of cell centres (m, map)."""
        rows, cols = self.shape
        x = self.origin_xy[0] + (np.arange(cols, dtype=np.float64) + 0.5) * self.resolution_m
        y = self.origin_xy[1] + (np.arange(rows, dtype=np.float64) + 0.5) * self.resolution_m
        return x, y

    def world_to_cell(self, xy: NDArray[np.float64]) -> NDArray[np.int64]:
        """Cells ``(N, 2)`` as ``(row, col)`` of points ``(N, 2)`` (m, map); may be out of range."""
        p = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        col = np.floor((p[:, 0] - self.origin_xy[0]) / self.resolution_m).astype(np.int64)
        row = np.floor((p[:, 1] - self.origin_xy[1]) / self.resolution_m).astype(np.int64)
        return np.stack([row, col], axis=1)

    def occupied_at(self, xy: NDArray[np.float64]) -> NDArray[np.bool_]:
        """Whether points ``(N, 2)`` fall in occupied cells (outside the grid counts as not)."""
        rc = self.world_to_cell(xy)
        rows, cols = self.shape
        ok = (rc[:, 0] >= 0) & (rc[:, 0] < rows) & (rc[:, 1] >= 0) & (rc[:, 1] < cols)
        out = np.zeros(rc.shape[0], dtype=bool)
        out[ok] = self.data[rc[ok, 0], rc[ok, 1]] == OCCUPIED
        return out

    def raycast(
        self, origin_xy: tuple[float, float], angles_rad: NDArray[np.float64], max_range_m: float
    ) -> NDArray[np.float64]:
        """Range (m) to the first occupied cell along each angle, ``inf`` if none within range.

        Sampled every quarter cell (accurate to about a quarter of the resolution).
        """
        step = self.resolution_m / 4.0
        t = np.arange(step, max_range_m + step, step)
        a = np.asarray(angles_rad, dtype=np.float64)
        px = origin_xy[0] + np.cos(a)[:, None] * t[None, :]
        py = origin_xy[1] + np.sin(a)[:, None] * t[None, :]
        occ = self.occupied_at(np.stack([px.ravel(), py.ravel()], axis=1)).reshape(px.shape)
        first = np.argmax(occ, axis=1)
        hit = occ[np.arange(a.shape[0]), first]
        return np.where(hit, t[first], np.inf)
