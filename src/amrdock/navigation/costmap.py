"""A 2D cost grid in a world frame (``map`` or ``odom``), nav2 ``Costmap2D`` semantics."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "FREE_SPACE",
    "INSCRIBED_INFLATED_OBSTACLE",
    "LETHAL_OBSTACLE",
    "MAX_NON_OBSTACLE",
    "NO_INFORMATION",
    "Costmap2D",
]

FREE_SPACE = 0
MAX_NON_OBSTACLE = 252
INSCRIBED_INFLATED_OBSTACLE = 253
LETHAL_OBSTACLE = 254
NO_INFORMATION = 255

Cells = NDArray[np.int64]  # (N, 2) as (row, col)


class Costmap2D:
    """uint8 costs ``(rows, cols)`` on an axis-aligned grid.

    Same geometry as :class:`amrdock.maps.grid.OccupancyGrid`: row 0 is the
    lowest y; cell ``(r, c)`` covers ``origin_xy + [c, r] * resolution_m`` to
    one cell further; ``origin_xy`` (m) is the lower-left corner of cell
    ``(0, 0)`` in the costmap's frame. Values follow nav2: ``FREE_SPACE`` 0,
    1..252 graded cost, ``INSCRIBED_INFLATED_OBSTACLE`` 253,
    ``LETHAL_OBSTACLE`` 254, ``NO_INFORMATION`` 255.

    The grid is mutable (layers write into it; a rolling window moves its
    origin with :meth:`update_origin`), as nav2's.
    """

    __slots__ = ("costs", "default_value", "origin_xy", "resolution_m")

    def __init__(
        self,
        costs: NDArray[np.uint8],
        resolution_m: float,
        origin_xy: tuple[float, float],
        *,
        default_value: int = NO_INFORMATION,
    ) -> None:
        arr = np.asarray(costs)
        if arr.ndim != 2 or arr.dtype != np.uint8:
            raise ValueError(f"costs must be a 2D uint8 array (got {arr.dtype} {arr.shape})")
        if not (math.isfinite(resolution_m) and resolution_m > 0.0):
            raise ValueError(f"resolution_m must be > 0 (got {resolution_m})")
        self.costs: NDArray[np.uint8] = arr
        self.resolution_m = float(resolution_m)
        self.origin_xy = (float(origin_xy[0]), float(origin_xy[1]))
        self.default_value = int(default_value)

    @classmethod
    def filled(
        cls,
        shape: tuple[int, int],
        resolution_m: float,
        origin_xy: tuple[float, float],
        value: int = NO_INFORMATION,
    ) -> Costmap2D:
        """A ``(rows, cols)`` costmap filled with ``value`` (also its default value)."""
        return cls(np.full(shape, value, dtype=np.uint8), resolution_m, origin_xy, default_value=value)

    @property
    def shape(self) -> tuple[int, int]:
        return (int(self.costs.shape[0]), int(self.costs.shape[1]))

    @property
    def size_m(self) -> tuple[float, float]:
        """``(width along x, height along y)`` in metres."""
        return (self.costs.shape[1] * self.resolution_m, self.costs.shape[0] * self.resolution_m)

    def copy(self) -> Costmap2D:
        return Costmap2D(
            self.costs.copy(), self.resolution_m, self.origin_xy, default_value=self.default_value
        )

    def reset(self) -> None:
        """Fill every cell with the default value."""
        self.costs.fill(self.default_value)

    def world_to_cell(self, xy: NDArray[np.float64]) -> Cells:
        """Cells ``(N, 2)`` as ``(row, col)`` of points ``(N, 2)`` (m, costmap frame); may be out of range."""
        p = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        col = np.floor((p[:, 0] - self.origin_xy[0]) / self.resolution_m).astype(np.int64)
        row = np.floor((p[:, 1] - self.origin_xy[1]) / self.resolution_m).astype(np.int64)
        return np.stack([row, col], axis=1)

    def cell_to_world(self, cells: NDArray[np.int64]) -> NDArray[np.float64]:
        """Centres ``(N, 2)`` as ``(x, y)`` (m, costmap frame) of cells ``(N, 2)`` as ``(row, col)``."""
        rc = np.asarray(cells, dtype=np.float64).reshape(-1, 2)
        x = self.origin_xy[0] + (rc[:, 1] + 0.5) * self.resolution_m
        y = self.origin_xy[1] + (rc[:, 0] + 0.5) * self.resolution_m
        return np.stack([x, y], axis=1)

    def in_bounds(self, cells: NDArray[np.int64]) -> NDArray[np.bool_]:
        """Whether cells ``(N, 2)`` as ``(row, col)`` lie in the grid, shape ``(N,)``."""
        rc = np.asarray(cells).reshape(-1, 2)
        rows, cols = self.shape
        out: NDArray[np.bool_] = (rc[:, 0] >= 0) & (rc[:, 0] < rows) & (rc[:, 1] >= 0) & (rc[:, 1] < cols)
        return out

    def cost_at(self, xy: NDArray[np.float64]) -> NDArray[np.uint8]:
        """Costs ``(N,)`` at points ``(N, 2)`` (m, costmap frame); ``NO_INFORMATION`` outside the grid."""
        rc = self.world_to_cell(xy)
        ok = self.in_bounds(rc)
        out = np.full(rc.shape[0], NO_INFORMATION, dtype=np.uint8)
        out[ok] = self.costs[rc[ok, 0], rc[ok, 1]]
        return out

    def update_origin(self, new_origin_xy: tuple[float, float]) -> None:
        """Move the grid (rolling window), keeping the costs of the overlapping cells.

        As nav2, the move is snapped to whole cells relative to the current
        origin; cells that enter the window get the default value.
        """
        res = self.resolution_m
        dc = math.floor((new_origin_xy[0] - self.origin_xy[0]) / res + 1e-9)
        dr = math.floor((new_origin_xy[1] - self.origin_xy[1]) / res + 1e-9)
        if dc == 0 and dr == 0:
            return
        self.origin_xy = (self.origin_xy[0] + dc * res, self.origin_xy[1] + dr * res)
        self.costs = _shifted(self.costs, dr, dc, self.default_value)


def _shifted(a: NDArray[np.uint8], dr: int, dc: int, fill: int) -> NDArray[np.uint8]:
    """``a`` re-indexed so new cell ``(r, c)`` is old ``(r + dr, c + dc)``; uncovered cells = ``fill``."""
    rows, cols = a.shape
    out = np.full_like(a, fill)
    r0, r1 = max(0, -dr), min(rows, rows - dr)
    c0, c1 = max(0, -dc), min(cols, cols - dc)
    if r0 < r1 and c0 < c1:
        out[r0:r1, c0:c1] = a[r0 + dr : r1 + dr, c0 + dc : c1 + dc]
    return out
